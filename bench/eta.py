#!/usr/bin/env python3
"""How right the progress ETA was over one run: reads the time-stamped
progress lines a run writes when stderr is not a terminal (`bedload run
... --progress-every S 2> LOG`, or a sweep's log with `--progress-every`)
and the run's end (`ended` in its manifest.json), and prints, for every
line with a whole-run estimate, the predicted and the actual wall time
left and the error of the predicted end against the run's whole wall time.

usage: bench/eta.py RUN_DIR LOG [LABEL]
LABEL: only the lines of that sweep run ("[3/9] run LABEL:").
Prints a Markdown table and the largest |error| (in % of the run's wall
time) after the first 5% of the run.
"""
import datetime
import json
import re
import sys
from pathlib import Path


def stamp(s):
    return datetime.datetime.strptime(s, "%Y-%m-%dT%H:%M:%SZ")


def seconds(hms):
    return sum(int(v) * {"h": 3600, "m": 60, "s": 1}[u] for v, u in re.findall(r"(\d+)([hms])", hms))


def main(run_dir, log, label=None):
    m = json.loads((Path(run_dir) / "manifest.json").read_text())
    end = stamp(m["ended"][:19] + "Z")
    rows = []
    start = None
    for line in Path(log).read_text().splitlines():
        mt = re.match(r"\[(\S+?)(?:\.\d+)?Z?\] (.*)", line)
        if not mt:
            continue
        if label is not None and f"] run {label}:" not in line:
            continue
        t = stamp(mt.group(1)[:19] + "Z")
        start = start or t
        me = re.search(r"\| ETA phase .*, run ([0-9hms ]+)$", line)
        if not me:
            continue
        ph = re.search(r"(settle|flow)\s+t = ([0-9.]+)", line)
        rows.append((t, seconds(me.group(1)), ph.group(1) if ph else "?", float(ph.group(2)) if ph else float("nan")))
    if start is None or not rows:
        print(f"eta.py: no progress lines with an ETA in {log}", file=sys.stderr)
        return 2
    total = (end - start).total_seconds()
    print(f"run {run_dir}: {total:.0f} s wall from the first line ({start}Z) to `ended` ({end}Z)\n")
    print("| elapsed (s) | phase, t (s) | ETA run (s) | actual left (s) | error of the predicted end, % of the run |")
    print("|---|---|---|---|---|")
    worst = 0.0
    for t, eta, ph, tsim in rows:
        el = (t - start).total_seconds()
        left = (end - t).total_seconds()
        err = 100.0 * (eta - left) / total
        if el >= 0.05 * total:
            worst = max(worst, abs(err))
        print(f"| {el:.0f} | {ph} {tsim:.3f} | {eta} | {left:.0f} | {err:+.1f} |")
    print(f"\nlargest |error| after the first 5% of the run: {worst:.1f}% of its wall time")
    return 0


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(*sys.argv[1:]))
