#!/usr/bin/env python3
"""The bed thickness of Table 2 (about 5, 16 and 25 d50 for 3000, 10 000
and 15 000 grains: runs 3, 3a and 3b) against both readings of the grain
sizes, from the collected runs.

The volume-weighted beds of runs 3 and 3a are measured: their mean bed
height eta (summary.json). Between them eta grows by a fixed height per
grain, the packing being the same, so 3b (15 000 grains) is that line
extended. The number-weighted bed is measured at 3000 grains
(paper-3-readings/number-weighting); at 10 000 and 15 000 its height per
added grain is the volume-weighted one times the ratio of the two beds'
mean grain volumes (mean d^3 over bed.csv), the packing again the same,
until runs 3a and 3b of paper-full-number/ (grain sizes by number) are
collected: then they are measured, with the scaled value beside them.
Every number is in mm and in nominal d50 (7.1 mm).

usage: bed_heights.py STUDY_DIR   (docs/validation/study) > table.md
"""
import csv
import json
import sys
from pathlib import Path

D50_MM = 7.1
PAPER = [("3", 3000, "~5"), ("3a", 10000, "~16"), ("3b", 15000, "~25")]


def eta_mm(run):
    s = json.loads((run / "analysis" / "summary.json").read_text())
    return s["intervals"]["eta_mm"]["estimate"]


def mean_d3(bed):
    with open(bed) as f:
        rows = list(csv.DictReader(f))
    return sum(float(r["d"]) ** 3 for r in rows) / len(rows), len(rows)


def main(study):
    s = Path(study)
    full, readings = s / "paper-full", s / "paper-3-readings"
    e3, e3a = eta_mm(full / "3"), eta_mm(full / "3a")
    en = eta_mm(readings / "number-weighting")
    v3, n3 = mean_d3(full / "3" / "bed.csv")
    vn, nn = mean_d3(readings / "number-weighting" / "bed.csv")
    assert n3 == nn == 3000, "both reference beds hold 3000 grains"
    per_grain = (e3a - e3) / (10000 - 3000)
    ratio = vn / v3
    print("| run | N | paper (Table 2) | grain sizes by volume | by number |")
    print("|---|---|---|---|---|")
    for label, n, paper in PAPER:
        vol = e3 + (n - 3000) * per_grain
        num = en + (n - 3000) * per_grain * ratio
        vm = "measured" if label in ("3", "3a") else "extended"
        nm = "measured" if label == "3" else "scaled"
        # the thick beds of the study at the default grain sizes, once run
        measured = s / "paper-full-number" / label / "analysis" / "summary.json"
        if label != "3" and measured.is_file():
            num = eta_mm(s / "paper-full-number" / label)
            nm = f"measured; scaled {en + (n - 3000) * per_grain * ratio:.1f}"
        print(
            f"| {label} | {n} | {paper} d50 | {vol:.1f} mm = **{vol / D50_MM:.1f} d50** ({vm}) "
            f"| {num:.1f} mm = **{num / D50_MM:.1f} d50** ({nm}) |"
        )
    print()
    print(
        f"(eta of the volume-weighted runs 3 and 3a: {e3:.2f} and {e3a:.2f} mm, so "
        f"{1000 * per_grain:.2f} um per added grain; number-weighted run 3: {en:.2f} mm; "
        f"mean grain volume of the number-weighted bed {ratio:.3f} times the volume-weighted "
        f"one's. Written by `python3 docs/validation/study/bed_heights.py docs/validation/study`.)"
    )
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
