#!/usr/bin/env python3
"""Each collected run over consecutive 5-s windows of its statistics window
(DEST/LABEL/windows/tSTART/summary.json, written by collect.sh), and the
standard error of the whole window's mean two ways: from the scatter of
the window means (SD / sqrt(n)) and from the block bootstrap of the whole
window. A ratio well above 1 says the bootstrap misses variability slower
than its blocks; a trend across the windows says the run was not yet
stationary. Prints a Markdown table.

usage: windows.py COLLECTED_SWEEP_DIR [LABEL ...]
"""
import json
import statistics
import sys
from pathlib import Path

Q = [("q_star", "q*", "{:.4f}"), ("eta_mm", "eta (mm)", "{:.2f}"),
     ("s_eta_d50", "s_eta/d50", "{:.3f}"), ("z_e_over_s_eta", "z~_e/s_eta", "{:.2f}")]


def main(sweep, labels):
    sweep = Path(sweep)
    if not labels:
        labels = sorted(p.parent.name for p in sweep.glob("*/windows"))
    print("| run | quantity | 5-s windows | SD/sqrt(n) | bootstrap se | ratio |")
    print("|---|---|---|---|---|---|")
    for l in labels:
        wins = sorted((sweep / l / "windows").glob("t*/summary.json"), key=lambda p: float(p.parent.name[1:]))
        if len(wins) < 2:
            continue
        ws = [json.loads(p.read_text())["intervals"] for p in wins]
        whole = json.loads((sweep / l / "analysis" / "summary.json").read_text())["intervals"]
        for k, name, fmt in Q:
            v = [w[k]["estimate"] for w in ws]
            se_w = statistics.stdev(v) / len(v) ** 0.5
            se_b = whole[k]["se"]
            print(f"| {l} | {name} | " + ", ".join(fmt.format(x) for x in v)
                  + f" | {se_w:.2g} | {se_b:.2g} | {se_w / se_b:.1f} |")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    main(sys.argv[1], sys.argv[2:])
