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

With --pairs A.json=SWEEP_DIR (realisation A of some runs as numbers,
docs/validation/study/replica-5998111.json, against the collected runs of
SWEEP_DIR of the same labels) and the --replica runs (each against the
reference), a second table gives each effect in units of the run-to-run
scatter measured by those pairs: sigma_d, the root mean square of the
pairs' relative differences (a - b) / |(a + b) / 2| times the reference's
|value|, is the standard deviation of the difference between two runs
that differ by nothing that matters, and each effect is (x - ref) / sigma_d.
sigma_d is never taken below sqrt(2) times the reference's bootstrap
standard error (the replicas show the bootstrap understates the scatter,
and one or two pairs can fall below it by chance); a quantity without a
pair gets that floor.

--pair DIR_A=DIR_B adds the pair of two collected runs that are
realisations of one run (a run on a second bed, say) to the pairs; as
sigma_d is relative, pairs from a study with other grain sizes count too.

With --paper TABLE3_CSV as well (the table3.csv `bedload report` writes,
with the paper's values in its *_paper columns), a third table sets every
run against the paper's values for the reference run: the relative
difference and the difference in units of one run's scatter, sigma_d /
sqrt 2 (the paper's number is one realisation; ours is another), with
sigma_d the pairs' relative scatter times the paper's |value| (the scatter
of a run at the level tested, not at the reference's: a reading that
doubles q* has twice the reference's scatter in q*), and never below the
run's own bootstrap standard error. A value
within 2 of those units is reproduced; the last column says whether q*, eta
and s_eta are reproduced together, the question of issue 17. The paper's
run is the reference's label unless --paper-run names another (the
reference number-weighting is the paper's run 3).

usage: effects.py REF_RUN_DIR [RUN_DIR ...] [--replica LABEL=RUN_DIR ...]
                  [--pairs A.json=SWEEP_DIR] [--pair DIR_A=DIR_B ...] [--paper TABLE3_CSV]
                  [--paper-run RUN] > table.md
Each RUN_DIR is a collected run (docs/validation/study/collect.sh):
RUN_DIR/analysis/summary.json. The label of a run is its directory name.
"""
import csv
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
    runs, replicas, pairs_from, paper_csv, it = [], [], [], None, iter(argv)
    dir_pairs = []
    paper_run = None
    for a in it:
        if a == "--replica":
            label, d = next(it).split("=", 1)
            replicas.append((label, d))
        elif a == "--pairs":
            pairs_from.append(next(it).split("=", 1))
        elif a == "--pair":
            dir_pairs.append(next(it).split("=", 1))
        elif a == "--paper":
            paper_csv = next(it)
        elif a == "--paper-run":
            paper_run = next(it)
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
    if pairs_from or replicas or dir_pairs:
        sig = scatter_table(ref_label, ref, rows, pairs(ref, replicas, pairs_from, dir_pairs))
        if paper_csv:
            paper_run = paper_run or ref_label
            paper_table(paper_run, rows, sig, paper_of(paper_csv, paper_run))
    return 0


# the columns of table3.csv that hold the paper's value of each quantity
PAPER_COLUMN = {
    "q_star": "q_star_paper",
    "eta_mm": "eta_mm_paper",
    "s_eta_d50": "s_eta_d50_paper",
    "z_e_d50": "z_e_d50_paper",
    "s_e_d50": "s_e_d50_paper",
    "z_e_over_s_eta": "z_e_over_s_eta_paper",
}
TOGETHER = ("q_star", "eta_mm", "s_eta_d50")


def paper_of(table3_csv, label):
    """The paper's values for run `label`, from a table3.csv of `bedload report`."""
    with open(table3_csv, newline="") as f:
        for row in csv.DictReader(f):
            if row["run"] == label:
                return {k: float(row[c]) for k, c in PAPER_COLUMN.items() if row.get(c)}
    raise SystemExit(f"effects.py: no run {label} in {table3_csv}")


def paper_table(ref_label, rows, sig, paper):
    print()
    print(f"Against the paper's run {ref_label}: each run's difference from the paper's value, "
          "relative and (in parentheses) in units of one run's scatter, sigma_d / sqrt 2 with "
          "sigma_d the pairs' relative scatter at the paper's value (never below the run's own "
          "bootstrap standard error); bold where it is more than 2 of those units (not reproduced).")
    print()
    print("| run | " + " | ".join(n for _, n, _ in QUANTITIES) + " | q*, eta and s_eta together |")
    print("|" + "---|" * (len(QUANTITIES) + 2))
    print(f"| paper, run {ref_label} | "
          + " | ".join(fmt.format(paper[k]) if k in paper else "-" for k, _, fmt in QUANTITIES)
          + " | |")
    for label, r, _ in rows:
        cells, ok = [], True
        for k, _, _ in QUANTITIES:
            if k not in paper or k not in sig:
                cells.append("-")
                continue
            x, y = r[k][0], paper[k]
            # one run's scatter at the paper's level, never below the run's
            # own bootstrap error
            rms = sig[k][2]
            one = max(rms * abs(y) / math.sqrt(2.0), r[k][1]) if rms is not None else r[k][1]
            z = (x - y) / one
            rel = (x - y) / abs(y)
            cell = f"{rel:+.1%} ({z:+.1f})"
            if abs(z) > 2:
                cell = f"**{cell}**"
                if k in TOGETHER:
                    ok = False
            cells.append(cell)
        print(f"| {label} | " + " | ".join(cells) + f" | {'yes' if ok else 'no'} |")


def pairs(ref, replicas, pairs_from, dir_pairs=()):
    """(label, {quantity: (a, b)}) of every pair of realisations."""
    out = [(f"{l} against the reference", {k: (load(d)[k][0], ref[k][0]) for k, _, _ in QUANTITIES})
           for l, d in replicas]
    for da, db in dir_pairs:
        a, b = load(da), load(db)
        out.append((f"{Path(da).name} against {Path(db).parent.name}/{Path(db).name}",
                     {k: (a[k][0], b[k][0]) for k, _, _ in QUANTITIES}))
    for a_json, sweep in pairs_from:
        rec = json.loads(Path(a_json).read_text())
        for label, ra in rec["runs"].items():
            p = Path(sweep) / label
            if not (p / "analysis" / "summary.json").is_file():
                continue
            b = load(p)
            out.append((f"run {label}, {rec['commit']} against {Path(sweep).name}",
                        {k: (ra[k][0], b[k][0]) for k, _, _ in QUANTITIES if k in ra}))
    return out


def scatter_table(ref_label, ref, rows, prs):
    sig = {}
    for k, _, fmt in QUANTITIES:
        rel = [(a - b) / abs(0.5 * (a + b)) for _, q in prs if k in q for a, b in [q[k]]]
        # the bootstrap's own standard deviation of a difference of two runs,
        # sqrt(2) se_ref: a floor, since the replicas show the bootstrap
        # understates the scatter (never overstates it) and few pairs can
        # fall below it by chance
        floor = math.sqrt(2.0) * ref[k][1]
        if rel:
            rms = math.sqrt(sum(r * r for r in rel) / len(rel))
            s = rms * abs(ref[k][0])
            how = f"{len(rel)} pair{'s' if len(rel) > 1 else ''}"
            if s < floor:
                how = f"bootstrap floor; {how}: {fmt.format(s)}"
                s = floor
            sig[k] = (s, how, rms)
        else:
            sig[k] = (floor, "bootstrap floor; no pair", None)
    print()
    print("In units of the run-to-run scatter: (x - " + ref_label + ") / sigma_d, with sigma_d "
          "the standard deviation of the difference between two realisations, from "
          f"{len(prs)} pairs ({'; '.join(l for l, _ in prs)}), and never below the "
          "bootstrap's own sqrt(2) se of the reference (the floor).")
    print()
    print("| run | " + " | ".join(n for _, n, _ in QUANTITIES) + " |")
    print("|" + "---|" * (len(QUANTITIES) + 1))
    cells = [f"{QUANTITIES[i][2].format(sig[k][0])} ({sig[k][1]})" if k in sig else "-"
             for i, (k, _, _) in enumerate(QUANTITIES)]
    print("| sigma_d | " + " | ".join(cells) + " |")
    for label, r, _ in rows[1:]:
        cells = []
        for k, _, _ in QUANTITIES:
            if k in sig and sig[k][0] > 0:
                z = (r[k][0] - ref[k][0]) / sig[k][0]
                cells.append(f"**{z:+.1f}**" if abs(z) >= 2 else f"{z:+.1f}")
            else:
                cells.append("-")
        print(f"| {label} | " + " | ".join(cells) + " |")
    print()
    print("Bold: at least 2 sigma_d, an effect beyond what a second realisation "
          "of the same run gives.")
    return sig


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
