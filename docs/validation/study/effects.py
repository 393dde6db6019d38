#!/usr/bin/env python3
"""The effect of each reading or addition on one paper run, in units of
the scatter: Table 3's numbers of each collected run beside the reference
run's, and their difference over the combined block-bootstrap standard
error, sqrt(se_x^2 + se_ref^2) (docs/analysis.md, "Intervals").

A replica of the reference (the same run made again, with a difference
that must not matter: another seed, or last-bit rounding) shows what a
null change looks like in the same units: if it comes out at 2-3 standard
errors, the bootstrap understates the run-to-run scatter, and the effects
must be read against the replica's spread rather than the bootstrap's.

usage: effects.py REF_RUN_DIR [RUN_DIR ...] [--replica LABEL=RUN_DIR ...] > table.md
Each RUN_DIR is a collected run (docs/validation/study/collect.sh):
RUN_DIR/analysis/summary.json. The label of a run is its directory name.
"""
import json
import math
import sys
from pathlib import Path

QUANTITIES = [
    ("q_star", "q*", "{:.4f}"),
    ("eta_mm", "eta (mm)", "{:.2f}"),
    ("s_eta_d50", "s_eta/d50", "{:.3f}"),
    ("z_e_d50", "z~_e/d50", "{:.3f}"),
    ("s_e_d50", "s_e/d50", "{:.3f}"),
    ("z_e_over_s_eta", "z~_e/s_eta", "{:.2f}"),
]


def load(d):
    s = json.loads((Path(d) / "analysis" / "summary.json").read_text())
    iv = s["intervals"]
    out = {k: (iv[k]["estimate"], iv[k]["se"], iv[k]["lo"], iv[k]["hi"]) for k, _, _ in QUANTITIES}
    out["events"] = s["entrainment"]["events"]
    return out


def main(argv):
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__, file=sys.stderr)
        return 2
    runs, replicas, it = [], [], iter(argv)
    for a in it:
        if a == "--replica":
            label, d = next(it).split("=", 1)
            replicas.append((label, d))
        else:
            runs.append((Path(a).name, a))
    (ref_label, ref_dir), others = runs[0], runs[1:]
    ref = load(ref_dir)
    rows = [("**" + ref_label + "** (reference)", ref, False)]
    rows += [(f"{l} (replica of {ref_label})", load(d), True) for l, d in replicas]
    rows += [(l, load(d), False) for l, d in others]
    head = "| run | " + " | ".join(n for _, n, _ in QUANTITIES) + " | events |"
    print(head)
    print("|" + "---|" * (len(QUANTITIES) + 2))
    for label, r, _ in rows:
        cells = []
        for k, _, fmt in QUANTITIES:
            est, se, lo, hi = r[k]
            cell = f"{fmt.format(est)} [{fmt.format(lo)}, {fmt.format(hi)}]"
            if r is not ref:
                z = (est - ref[k][0]) / math.hypot(se, ref[k][1])
                cell += f" ({z:+.1f})"
            cells.append(cell)
        print(f"| {label} | " + " | ".join(cells) + f" | {r['events']} |")
    print()
    print(f"Each cell: the estimate, its 95 % block-bootstrap interval and, in "
          f"parentheses, its difference from {ref_label} over the combined "
          f"standard error sqrt(se^2 + se_ref^2).")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
