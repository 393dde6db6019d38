#!/usr/bin/env python3
"""Table 2 with a combination of readings (a sweep collected into
STUDY_DIR/NAME, e.g. paper-full-sieve-threshold) beside the same runs at
the former defaults (paper-full-number/: the tracker on u_x < u_f and the
flow's lengths in nominal d50, the defaults until 2026-12-22) and the
paper's Table 3: q* with its
block-bootstrap interval, eta, s_eta/d50, z~_e/s_eta at the trigger frame
(the default reading) and at the last stationary frame (readings.csv),
eq. 15 fitted to the runs 1-7 collected (number_study.fit), eq. 18 at the
paper's tau_c* (number_study.fit_eq18), and how far each study lies from
the paper's Table 3 over those runs (closeness).

usage: combination.py STUDY_DIR NAME > table.md
"""
import csv
import importlib.util
import math
import sys
from pathlib import Path

ORDER = ["1", "2", "3", "4", "5", "6", "7", "3a", "3b"]
TABLE2 = ORDER[:7]  # the runs of eqs. 15 and 18


def _number_study():
    spec = importlib.util.spec_from_file_location("number_study", Path(__file__).with_name("number_study.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


NS = _number_study()
summary = NS.summary


def last_stationary(run):
    with open(run / "analysis" / "readings.csv", newline="") as f:
        for row in csv.DictReader(f):
            if row["reading"] == "event frame = last-stationary":
                return float(row["z_e_over_s_eta"])
    return None


def paper_cell(p, key, fmt):
    """The paper's value of a Table 3 column, or "-" where it gives none
    (runs 3a and 3b)."""
    return format(float(p[key]), fmt) if p.get(key) else "-"


def closeness(pairs):
    """(rms relative difference, mean relative difference) of [(ours,
    paper)]: how far a study's column lies from the paper's."""
    rel = [(a - b) / b for a, b in pairs]
    return math.sqrt(sum(r * r for r in rel) / len(rel)), sum(rel) / len(rel)


def main(study, name):
    s = Path(study)
    paper = NS.paper_table3(s)
    print("| run | tau* | q* | eta (mm) | s_eta/d50 | z~_e/s_eta, trigger frame | last stationary frame | events |")
    print("|---|---|---|---|---|---|---|---|")
    law, dflt, runs = [], [], []
    cols = {k: ([], []) for k in ("q*", "s_eta/d50", "z~_e/s_eta", "z~_e/s_eta at the last stationary frame")}
    eq18 = ([], [], [])
    for label in ORDER:
        run = s / name / label
        sc = summary(run)
        if sc is None:
            continue
        num = s / "paper-full-number" / label
        sn = summary(num)
        p = paper[label]
        iv = sc["intervals"]
        q = iv["q_star"]
        cells = [
            label,
            f"{sc['run']['tau_star']:.4f}",
            f"**{q['estimate']:.4f}** [{q['lo']:.4f}, {q['hi']:.4f}] / "
            f"{sn['intervals']['q_star']['estimate']:.4f} / {paper_cell(p, 'q_star_paper', '.4f')}",
            f"**{iv['eta_mm']['estimate']:.2f}** / {sn['intervals']['eta_mm']['estimate']:.2f} / "
            f"{paper_cell(p, 'eta_mm_paper', '.2f')}",
            f"**{iv['s_eta_d50']['estimate']:.3f}** / {sn['intervals']['s_eta_d50']['estimate']:.3f} / "
            f"{paper_cell(p, 's_eta_d50_paper', '.3f')}",
            f"**{iv['z_e_over_s_eta']['estimate']:.2f}** / {sn['intervals']['z_e_over_s_eta']['estimate']:.2f} / "
            f"{paper_cell(p, 'z_e_over_s_eta_paper', '.2f')}",
            f"**{last_stationary(run):.2f}** / {last_stationary(num):.2f}",
            str(sc["entrainment"]["events"]),
        ]
        print("| " + " | ".join(cells) + " |")
        t = sc["run"]["tau_star"]
        if label not in TABLE2:
            continue
        for k, key, pk in (("q*", "q_star", "q_star_paper"), ("s_eta/d50", "s_eta_d50", "s_eta_d50_paper"),
                           ("z~_e/s_eta", "z_e_over_s_eta", "z_e_over_s_eta_paper")):
            cols[k][0].append((iv[key]["estimate"], float(p[pk])))
            cols[k][1].append((sn["intervals"][key]["estimate"], float(p[pk])))
        ls = "z~_e/s_eta at the last stationary frame"
        cols[ls][0].append((last_stationary(run), float(p["z_e_over_s_eta_paper"])))
        cols[ls][1].append((last_stationary(num), float(p["z_e_over_s_eta_paper"])))
        for i, v in enumerate((iv["s_eta_d50"]["estimate"], sn["intervals"]["s_eta_d50"]["estimate"],
                               float(p["s_eta_d50_paper"]))):
            eq18[i].append((t, v))
        law.append((t, q["estimate"]))
        dflt.append((t, sn["intervals"]["q_star"]["estimate"]))
        runs.append(label)
    print()
    fc, fd = NS.fit(law), NS.fit(dflt)
    if fc:
        print(f"Eq. 15 fitted to runs {', '.join(sorted(runs))} (least squares on q*^(2/3)): with the "
              f"combination a_q = {fc[0]:.2f}, tau_c* = {fc[1]:.4f}; with the former defaults, the same runs, "
              f"a_q = {fd[0]:.2f}, tau_c* = {fd[1]:.4f}; paper 2.59 and 0.051.")
        e = [NS.fit_eq18(x) for x in eq18]
        print()
        print(f"Eq. 18 at the paper's tau_c* = 0.051 on the same runs: a_eta = {e[0][0]:.3f}, "
              f"b_eta = {e[0][1]:.3f} with the combination; {e[1][0]:.3f}, {e[1][1]:.3f} with the former defaults; "
              f"{e[2][0]:.3f}, {e[2][1]:.3f} from the paper's own Table 3 values.")
        print()
        print("Distance from the paper's Table 3 over these runs, rms (mean) of the relative difference: "
              + "; ".join(f"{k} {closeness(c)[0]:.0%} ({closeness(c)[1]:+.0%}) with the combination, "
                          f"{closeness(d)[0]:.0%} ({closeness(d)[1]:+.0%}) with the former defaults"
                          for k, (c, d) in cols.items()) + ".")
    else:
        print(f"Eq. 15 needs three of runs 1-7; collected: {', '.join(runs) or 'none'}.")
    print()
    print(f"(Each cell: **{name}** / the same run with the former defaults (paper-full-number/) / the paper's "
          "Table 3; the last stationary frame has no paper column, the paper's -1.95 etc. being "
          f"its only reading. Written by `python3 docs/validation/study/combination.py "
          f"docs/validation/study {name}`.)")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
