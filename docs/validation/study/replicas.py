#!/usr/bin/env python3
"""Two realisations of the same runs side by side: A from a JSON record
(docs/validation/study/replica-5998111.json), B from the collected runs
(docs/validation/study/paper-full/LABEL/analysis/summary.json), with
z = (B - A) / sqrt(se_A^2 + se_B^2), each se from a 95 % interval as
(hi - lo) / 3.92. Prints a Markdown table.

usage: replicas.py A.json COLLECTED_SWEEP_DIR
"""
import json
import math
import sys
from pathlib import Path

Q = [("q_star", "q*", "{:.4f}"), ("eta_mm", "eta (mm)", "{:.2f}"),
     ("s_eta_d50", "s_eta/d50", "{:.3f}"), ("z_e_over_s_eta", "z~_e/s_eta", "{:.2f}")]


def main(a_json, sweep):
    a = json.loads(Path(a_json).read_text())
    print("| run | quantity | A (" + a["commit"] + ") | B (collected) | B - A | z |")
    print("|---|---|---|---|---|---|")
    for label, ra in a["runs"].items():
        p = Path(sweep) / label / "analysis" / "summary.json"
        if not p.is_file():
            continue
        b = json.loads(p.read_text())["intervals"]
        for k, name, fmt in Q:
            va = ra[k]
            vb = b[k]
            fa = fmt.format(va[0]) + (f" [{fmt.format(va[1])}, {fmt.format(va[2])}]" if len(va) == 3 else "")
            fb = f"{fmt.format(vb['estimate'])} [{fmt.format(vb['lo'])}, {fmt.format(vb['hi'])}]"
            d = vb["estimate"] - va[0]
            if len(va) == 3:
                z = d / math.hypot((va[2] - va[1]) / 3.92, vb["se"])
                zs = f"{z:+.1f}"
            else:
                zs = "-"
            print(f"| {label} | {name} | {fa} | {fb} | {fmt.format(d)} | {zs} |")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    main(sys.argv[1], sys.argv[2])
