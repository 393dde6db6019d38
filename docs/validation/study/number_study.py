#!/usr/bin/env python3
"""The study of Table 2 at the default grain sizes (drawn by number, since
2026-12-20), with the tracker on u_x < u_f and the flow's lengths in
nominal d50 (the defaults until 2026-12-22), beside the same runs with grain sizes by volume and the paper,
from the collected runs.

For each run of paper-full-number/ that has been collected (run 3 is
paper-3-readings/number-weighting, which has that run's keys), the row gives
q*, eta, s_eta/d50 and z~_e/s_eta with their block-bootstrap intervals, the
same run of paper-full/ (grain sizes by volume) and the paper's Table 3.
Below it, the transport law of eq. 15 fitted to the runs 1-7 collected in
both studies (the same runs in each), by least squares on
q*^(2/3) = a_q^(2/3) (tau* - tau_c*): a_q = slope^1.5, tau_c* =
-intercept/slope, with the paper's a_q 2.59 and tau_c* 0.051; and the
roughness law of eq. 18, s_eta/d50 = a_eta (tau* - tau_c*)^b_eta, fitted at
the paper's tau_c* = 0.051 (least squares on the logarithms) to both
studies and to the paper's own Table 3 values: the generated report fits
eq. 18 at each study's own fitted tau_c*, so a bed that needs a higher
stress to move shows a flatter law there even with the same roughness.

usage: number_study.py STUDY_DIR   (docs/validation/study) > table.md
"""
import csv
import json
import math
import sys
from pathlib import Path

ORDER = ["1", "2", "3", "4", "5", "6", "7", "3a", "3b"]
# the paper's Table 3, as the columns *_paper of the table3.csv that
# `bedload report` wrote for a study with every run of Table 2 (make.sh step
# 1, the study at the former defaults), relative to docs/validation
PAPER_TABLE3 = "report-number/table3.csv"


def paper_table3(study):
    """{run label: row} of the paper's Table 3 (PAPER_TABLE3) for the
    study folder `study` (docs/validation/study)."""
    with open(Path(study).parent / PAPER_TABLE3, newline="") as f:
        return {r["run"]: r for r in csv.DictReader(f)}
# the keys of summary.json's intervals, how to print them, the paper's
# column of PAPER_TABLE3
QUANT = [
    ("q_star", "{:.4f}", "q_star_paper"),
    ("eta_mm", "{:.2f}", "eta_mm_paper"),
    ("s_eta_d50", "{:.3f}", "s_eta_d50_paper"),
    ("z_e_over_s_eta", "{:.2f}", "z_e_over_s_eta_paper"),
]


def summary(run):
    f = run / "analysis" / "summary.json"
    return json.loads(f.read_text()) if f.is_file() else None


def line(xs, ys):
    """(slope, intercept) of the least-squares line through (xs, ys)."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
    return slope, my - slope * mx


def fit(points):
    """(a_q, tau_c*) of eq. 15 from [(tau*, q*)], or None below 3 runs."""
    if len(points) < 3:
        return None
    slope, icpt = line([t for t, _ in points], [q ** (2.0 / 3.0) for _, q in points])
    return slope**1.5, -icpt / slope


def fit_eq18(points, tau_c=0.051):
    """(a_eta, b_eta) of eq. 18 from [(tau*, s_eta/d50)] at a given tau_c*,
    least squares on ln s_eta = ln a_eta + b_eta ln(tau* - tau_c*); None
    below 3 runs or with a tau* at or below tau_c*."""
    if len(points) < 3 or any(t <= tau_c for t, _ in points):
        return None
    slope, icpt = line([math.log(t - tau_c) for t, _ in points], [math.log(s) for _, s in points])
    return math.exp(icpt), slope


def main(study):
    s = Path(study)
    paper = paper_table3(s)
    rows, law, in_law = [], {"number": [], "volume": []}, []
    rough = {"number": [], "volume": [], "paper": []}
    for label in ORDER:
        num = s / "paper-full-number" / label
        if label == "3" and not (num / "analysis" / "summary.json").is_file():
            num = s / "paper-3-readings" / "number-weighting"
        sn, sv = summary(num), summary(s / "paper-full" / label)
        if sn is None:
            continue
        cells = [label, f"{sn['run']['tau_star']:.4f}"]
        for key, fmt, pkey in QUANT:
            iv = sn["intervals"][key]
            c = f"**{fmt.format(iv['estimate'])}** [{fmt.format(iv['lo'])}, {fmt.format(iv['hi'])}]"
            v = fmt.format(sv["intervals"][key]["estimate"]) if sv else "-"
            p = paper.get(label, {}).get(pkey, "")
            p = fmt.format(float(p)) if p else "-"
            cells.append(f"{c} / {v} / {p}")
        cells.append(str(sn["entrainment"]["events"]))
        rows.append("| " + " | ".join(cells) + " |")
        if label in ("1", "2", "3", "4", "5", "6", "7") and sv is not None:
            t = sn["run"]["tau_star"]
            law["number"].append((t, sn["intervals"]["q_star"]["estimate"]))
            law["volume"].append((t, sv["intervals"]["q_star"]["estimate"]))
            in_law.append(label)
            rough["number"].append((t, sn["intervals"]["s_eta_d50"]["estimate"]))
            rough["volume"].append((t, sv["intervals"]["s_eta_d50"]["estimate"]))
            rough["paper"].append((t, float(paper[label]["s_eta_d50_paper"])))
    print(
        "| run | tau* | q* | eta (mm) | s_eta/d50 | z~_e/s_eta | events (by number) |"
    )
    print("|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    print()
    fn, fv = fit(law["number"]), fit(law["volume"])
    runs = ", ".join(sorted(in_law))
    if fn and fv:
        print(
            f"Eq. 15 fitted to runs {runs} (least squares on q*^(2/3)): by number "
            f"a_q = {fn[0]:.2f}, tau_c* = {fn[1]:.4f}; by volume, the same runs, "
            f"a_q = {fv[0]:.2f}, tau_c* = {fv[1]:.4f}; paper 2.59 and 0.051."
        )
    else:
        print(f"Eq. 15 needs three of runs 1-7 in both studies; collected by number: {runs or 'none'}.")
    rn, rv, rp = (fit_eq18(rough[k]) for k in ("number", "volume", "paper"))
    if rn and rv and rp:
        print()
        print(
            f"Eq. 18 fitted to the same runs at the paper's tau_c* = 0.051 (least squares on "
            f"the logarithms): by number a_eta = {rn[0]:.3f}, b_eta = {rn[1]:.3f}; by volume "
            f"a_eta = {rv[0]:.3f}, b_eta = {rv[1]:.3f}; the paper's Table 3 values the same way "
            f"a_eta = {rp[0]:.3f}, b_eta = {rp[1]:.3f} (its Table 4: 0.84 and 0.29)."
        )
    print()
    print(
        "(Each cell: **grain sizes by number** (the former defaults otherwise) with its block-bootstrap "
        "interval / the same run with grain sizes by volume (paper-full/) / the paper's "
        "Table 3. Run 3 by number is paper-3-readings/number-weighting. Written by "
        "`python3 docs/validation/study/number_study.py docs/validation/study`.)"
    )
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
