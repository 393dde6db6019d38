#!/usr/bin/env python3
"""Memory traffic per particle-step, noise-free: valgrind's cachegrind
simulates the caches, so the same binary and inputs give the same counts
whatever else the machine is doing (the VM's timings vary by up to 2x from
one minute to the next; these do not).

For each binary, `bedload bench` runs under cachegrind for S and 2S steps;
the difference divided by S N is printed per particle-step: instructions,
data references, first-level data-cache misses and last-level data-cache
misses (reads and writes). The last level is what `--ll` says: by default
512 KiB, 8-way (the L2 of a Zen 3 core, so its misses are the lines the L3
or DRAM must deliver); `--ll 33554432,16,64` gives a 32 MiB L3, whose misses
at 108 000 grains are the lines that stream from DRAM.

  bench/cachegrind.py [--steps S] [--grains N] [--ll SIZE,ASSOC,LINE]
                      [--kernel avx2] BIN... -- BENCH-OPTIONS

The bench options must name one integrator and one fluid setting (the
bench's defaults run several, whose counts would be summed). Binaries are
taken relative to the current directory, a relative --bed relative to the
repository root (where the bench runs).

Example (the bench bed, Verlet, fluid off, two builds side by side):
  bench/cachegrind.py --steps 50 old/bedload target/release/bedload -- \
      --integrators verlet --fluid off
"""
import argparse
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COUNTS = [
    ("instructions", r"I\s+refs:\s+([0-9,]+)"),
    ("data refs", r"D\s+refs:\s+([0-9,]+)"),
    ("D1 misses", r"D1\s+misses:\s+([0-9,]+)"),
    ("LL misses", r"LLd\s+misses:\s+([0-9,]+)"),
]


def totals(binary, steps, args, ll, kernel):
    """Cachegrind's program totals of one `bedload bench` run."""
    cmd = ["valgrind", "--tool=cachegrind", "--cache-sim=yes", f"--LL={ll}",
           "--cachegrind-out-file=/dev/null", binary, "bench", "--threads", "1",
           "--reps", "1", "--steps", str(steps)] + args
    env = dict(os.environ, BEDLOAD_KERNEL=kernel)
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT)
    if r.returncode != 0:
        sys.exit(f"{binary}: bedload bench failed (exit {r.returncode}):\n{r.stderr[-2000:]}")
    out = {}
    for name, pat in COUNTS:
        m = re.search(pat, r.stderr)
        if not m:
            sys.exit(f"{binary}: no cachegrind totals (exit {r.returncode}):\n{r.stderr[-2000:]}")
        out[name] = int(m.group(1).replace(",", ""))
    return out


def main():
    argv = sys.argv[1:]
    if "--" not in argv:
        sys.exit("usage: bench/cachegrind.py [options] BIN... -- BENCH-OPTIONS")
    k = argv.index("--")
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--grains", type=int, default=None,
                   help="grains of the bed (default: counted from --bed or bench/bed-3000.csv)")
    p.add_argument("--ll", default="524288,8,64")
    p.add_argument("--kernel", default="avx2")
    p.add_argument("bins", nargs="+")
    o = p.parse_args(argv[:k])
    args = argv[k + 1:]
    # one configuration per run, so that the counts divide by one S N
    for a in args:
        if a.split("=")[0] in ("--threads", "--reps", "--steps"):
            sys.exit(f"{a}: set by this script (one thread, one repetition, --steps here)")
    for flag in ("--integrators", "--fluid"):
        v = [args[i + 1] for i, a in enumerate(args[:-1]) if a == flag]
        v += [a.split("=", 1)[1] for a in args if a.startswith(flag + "=")]
        if len(v) != 1 or "," in v[0]:
            sys.exit(f"give exactly one {flag} value (the bench's default runs several)")
    bins = [os.path.abspath(b) for b in o.bins]
    n = o.grains
    if n is None:
        bed = "bench/bed-3000.csv"
        for i, a in enumerate(args):
            if a == "--bed" and i + 1 < len(args):
                bed = args[i + 1]
            elif a.startswith("--bed="):
                bed = a.split("=", 1)[1]
        with open(os.path.join(ROOT, bed)) as f:
            n = sum(1 for _ in f) - 1
    print(f"per particle-step (N = {n}, {o.steps} and {2 * o.steps} steps, LL {o.ll}, "
          f"BEDLOAD_KERNEL={o.kernel}, which falls back to the default path where the CPU "
          f"lacks it): " + ", ".join(c[0] for c in COUNTS))
    for b in bins:
        a, c = totals(b, o.steps, args, o.ll, o.kernel), totals(b, 2 * o.steps, args, o.ll, o.kernel)
        vals = "  ".join(f"{(c[x] - a[x]) / (o.steps * n):9.2f}" for x, _ in COUNTS)
        print(f"  {vals}  {b}")


if __name__ == "__main__":
    main()
