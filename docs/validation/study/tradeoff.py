#!/usr/bin/env python3
"""The peak entrainment height against the transport rate, over every run
on the number-weighted bed: each reading of run 3 (at the former defaults,
paper-3-readings/number-*, and around the defaults,
paper-3-readings-defaults/*), Table 2 at the defaults
(paper-full-sieve-threshold/) and at the former defaults
(paper-full-number/), beside the paper's Table 3.

It asks whether any choice moves the peak z~_e/s_eta toward the paper's
-2 without moving q* away from the paper's: if the runs fall on one curve
of the peak against q*, the peak is set by how hard the flow drives the
bed, and the paper's pairs (q*, peak) that lie off that curve are not
reached by any reading on it.

usage: tradeoff.py STUDY_DIR TABLE3_CSV OUT_SVG > table.md

STUDY_DIR is docs/validation/study; TABLE3_CSV a table3.csv of
`bedload report` (its *_paper columns give the paper's values); OUT_SVG
the figure (two panels: the event's height at the trigger frame of eq. 19,
the default reading, and at the last stationary frame). The figure is
plain SVG written here, with no plotting library, so that the study's
scripts need nothing beyond Python's standard library.
"""
import csv
import json
import math
import os
import sys
from pathlib import Path


def last_stationary(run):
    """z~_e/s_eta read at the last stationary frame (readings.csv), or None."""
    p = run / "analysis" / "readings.csv"
    if not p.exists():
        return None
    with p.open() as f:
        for row in csv.DictReader(f):
            if row["reading"] == "event frame = last-stationary":
                return float(row["z_e_over_s_eta"])
    return None


def point(run, group, label):
    """One run's (q*, peak at the trigger frame, at the last stationary frame)."""
    s = run / "analysis" / "summary.json"
    if not s.exists():
        return None
    d = json.loads(s.read_text())
    return {
        "group": group,
        "label": label,
        "q": d["transport"]["q_star_mean"],
        "trig": d["entrainment"]["z_e_over_s_eta"],
        "last": last_stationary(run),
        "events": d["entrainment"]["events"],
    }


GROUPS = [
    ("defaults", "run 3, one reading changed around the defaults", "#d62728"),
    ("former", "run 3, one reading changed at the former defaults", "#1f77b4"),
    ("study", "Table 2 at the defaults (runs 1-7, 3a, 3b)", "#2ca02c"),
    ("study-former", "Table 2 at the former defaults", "#9467bd"),
    ("paper", "the paper, Table 3 (runs 1-7; its one reading, in both panels)", "#000000"),
]


def collect(study, table3):
    pts = []
    ref = point(study / "paper-full-sieve-threshold" / "3", "defaults", "3 (defaults)")
    if ref:
        pts.append(ref)
    rd = study / "paper-3-readings-defaults"
    if rd.is_dir():
        for r in sorted(rd.iterdir()):
            p = point(r, "defaults", r.name)
            if p:
                pts.append(p)
    for r in sorted((study / "paper-3-readings").glob("number-*")):
        if r.name in ("number-sieve-d50-threshold", "number-tracker-speed"):
            # run 3 of the study at the defaults (above), and the run that
            # gave the former defaults' run to the bit
            continue
        lab = r.name[len("number-"):]
        p = point(r, "former", "former defaults" if lab == "weighting" else lab)
        if p:
            pts.append(p)
    for grp, sweep in (("study", "paper-full-sieve-threshold"), ("study-former", "paper-full-number")):
        for lab in ["1", "2", "4", "5", "6", "7", "3a", "3b"]:
            p = point(study / sweep / lab, grp, lab)
            if p:
                pts.append(p)
    with open(table3) as f:
        for row in csv.DictReader(f):
            if row["q_star_paper"] and row["z_e_over_s_eta_paper"]:
                pts.append({
                    "group": "paper", "label": row["run"],
                    "q": float(row["q_star_paper"]),
                    "trig": float(row["z_e_over_s_eta_paper"]),
                    "last": None, "events": None,
                })
    return pts


def line(pts, key):
    """Least squares of the peak (`key`) against ln q*: (a, b, rms residual, n)."""
    xy = [(math.log(p["q"]), p[key]) for p in pts if p[key] is not None]
    n = len(xy)
    if n < 3:
        return None
    mx = sum(x for x, _ in xy) / n
    my = sum(y for _, y in xy) / n
    sxx = sum((x - mx) ** 2 for x, _ in xy)
    b = sum((x - mx) * (y - my) for x, y in xy) / sxx
    a = my - b * mx
    rms = math.sqrt(sum((y - (a + b * x)) ** 2 for x, y in xy) / (n - 2))
    return a, b, rms, n


# ---------------------------------------------------------------- the figure
W, H = 980, 470
PANEL_W, PANEL_H = 400, 330
LEFT, TOP = 80, 50
GAP = 90
QMIN, QMAX = 0.005, 0.25
YMIN, YMAX = -3.5, 0.0


def xmap(q, x0):
    return x0 + PANEL_W * (math.log10(q) - math.log10(QMIN)) / (math.log10(QMAX) - math.log10(QMIN))


def ymap(y):
    return TOP + PANEL_H * (YMAX - y) / (YMAX - YMIN)


def marker(group, x, y, color):
    if group == "paper":
        pts = []
        for k in range(10):
            r = 7 if k % 2 == 0 else 3
            a = math.pi / 2 + k * math.pi / 5
            pts.append(f"{x + r * math.cos(a):.1f},{y - r * math.sin(a):.1f}")
        return f'<polygon points="{" ".join(pts)}" fill="{color}"/>'
    if group in ("study", "study-former"):
        return (f'<rect x="{x - 4:.1f}" y="{y - 4:.1f}" width="8" height="8" '
                f'fill="{color if group == "study" else "none"}" stroke="{color}" stroke-width="1.5"/>')
    fill = color if group == "defaults" else "none"
    return f'<circle cx="{x:.1f}" cy="{y:.1f}" r="4" fill="{fill}" stroke="{color}" stroke-width="1.5"/>'


def panel(out, x0, title, key, pts, fit):
    colors = {g: c for g, _, c in GROUPS}
    out.append(f'<rect x="{x0}" y="{TOP}" width="{PANEL_W}" height="{PANEL_H}" fill="none" stroke="#333"/>')
    out.append(f'<text x="{x0 + PANEL_W / 2}" y="{TOP - 12}" text-anchor="middle" font-size="14">{title}</text>')
    for q in (0.005, 0.01, 0.02, 0.05, 0.1, 0.2):
        x = xmap(q, x0)
        out.append(f'<line x1="{x:.1f}" y1="{TOP}" x2="{x:.1f}" y2="{TOP + PANEL_H}" stroke="#ddd"/>')
        out.append(f'<text x="{x:.1f}" y="{TOP + PANEL_H + 16}" text-anchor="middle" font-size="11">{q:g}</text>')
    for k in range(8):
        y = YMIN + 0.5 * k
        yy = ymap(y)
        out.append(f'<line x1="{x0}" y1="{yy:.1f}" x2="{x0 + PANEL_W}" y2="{yy:.1f}" stroke="#ddd"/>')
        out.append(f'<text x="{x0 - 6}" y="{yy + 4:.1f}" text-anchor="end" font-size="11">{y:.1f}</text>')
    yy = ymap(-2.0)
    out.append(f'<line x1="{x0}" y1="{yy:.1f}" x2="{x0 + PANEL_W}" y2="{yy:.1f}" stroke="#888" stroke-dasharray="5,4"/>')
    out.append(f'<text x="{x0 + 4}" y="{yy - 4:.1f}" font-size="10" fill="#555">2 s_eta above the mean bed</text>')
    out.append(f'<text x="{x0 + PANEL_W / 2}" y="{TOP + PANEL_H + 36}" text-anchor="middle" font-size="12">q* (log scale)</text>')
    out.append(f'<text x="{x0 - 48}" y="{TOP + PANEL_H / 2}" text-anchor="middle" font-size="12" '
               f'transform="rotate(-90 {x0 - 48} {TOP + PANEL_H / 2})">z~_e / s_eta (negative: above the mean bed)</text>')
    if fit is not None:
        a, b = fit[0], fit[1]
        seg = []
        for k in range(41):
            q = QMIN * (QMAX / QMIN) ** (k / 40)
            y = a + b * math.log(q)
            if YMIN <= y <= YMAX:
                seg.append(f"{xmap(q, x0):.1f},{ymap(y):.1f}")
        out.append(f'<polyline points="{" ".join(seg)}" fill="none" stroke="#d62728" stroke-width="1" stroke-dasharray="2,3"/>')
        out.append(f'<text x="{x0 + 6}" y="{TOP + PANEL_H - 8}" font-size="10" fill="#d62728">dotted: line through the readings of run 3, {a:.2f} + {b:.2f} ln q*</text>')
    for p in pts:
        y = p["trig"] if (key == "trig" or p["group"] == "paper") else p["last"]
        if y is None or not (QMIN <= p["q"] <= QMAX) or not (YMIN <= y <= YMAX):
            continue
        x, yy = xmap(p["q"], x0), ymap(y)
        out.append(marker(p["group"], x, yy, colors[p["group"]]))
        if p["group"] in ("defaults", "paper", "study"):
            out.append(f'<text x="{x + 6:.1f}" y="{yy - 5:.1f}" font-size="9" fill="{colors[p["group"]]}">{p["label"]}</text>')


def figure(pts, fits, path):
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" '
           f'font-family="DejaVu Sans, Arial, sans-serif">',
           f'<rect width="{W}" height="{H}" fill="white"/>']
    panel(out, LEFT, "at the trigger frame of eq. 19 (the default)", "trig", pts, fits["trig"])
    panel(out, LEFT + PANEL_W + GAP, "at the last stationary frame", "last", pts, fits["last"])
    ly = TOP + PANEL_H + 52
    x = LEFT
    colors = {g: c for g, _, c in GROUPS}
    for g, name, _ in GROUPS:
        out.append(marker(g, x, ly, colors[g]))
        out.append(f'<text x="{x + 10}" y="{ly + 4}" font-size="11">{name}</text>')
        x += 10 + 6.0 * len(name) + 24
        if x > W - 250:
            x, ly = LEFT, ly + 18
    out.append("</svg>")
    Path(path).write_text("\n".join(out) + "\n")


def main(argv):
    if len(argv) != 4:
        sys.exit(__doc__)
    study, table3, svg = Path(argv[1]), argv[2], argv[3]
    pts = collect(study, table3)
    # the readings of run 3 about one curve: a straight line of the peak
    # against ln q*, fitted to them for each reading of the event's frame
    r3 = [p for p in pts if p["group"] in ("defaults", "former")]
    fits = {key: line(r3, key) for key in ("trig", "last")}
    figure(pts, fits, svg)
    names = {g: n for g, n, _ in GROUPS}
    fit = fits["trig"]
    print("| group | run | q* | z~_e/s_eta, trigger frame | off the line | last stationary frame | events |")
    print("|---|---|---|---|---|---|---|")
    for p in sorted(pts, key=lambda p: (list(names).index(p["group"]), p["q"])):
        last = "-" if p["last"] is None else f"{p['last']:.2f}"
        ev = "-" if p["events"] is None else str(p["events"])
        off = "-"
        if fit is not None and p["group"] in ("defaults", "former"):
            off = f"{p['trig'] - (fit[0] + fit[1] * math.log(p['q'])):+.2f}"
        print(f"| {names[p['group']]} | {p['label']} | {p['q']:.4f} | {p['trig']:.2f} | {off} | {last} | {ev} |")
    paper3 = next((p for p in pts if p["group"] == "paper" and p["label"] == "3"), None)
    for key, name in (("trig", "the trigger frame"), ("last", "the last stationary frame")):
        fit = fits[key]
        if fit is None:
            continue
        a, b, rms, n = fit
        print()
        print(f"At {name}, the {n} readings of run 3 on the number-weighted bed (tau* = 0.1044, both sets of "
              f"defaults) against a straight line in ln q*: z~_e/s_eta = {a:.2f} + {b:.3f} ln q*, "
              f"rms residual {rms:.2f}.", end="")
        if paper3:
            at = a + b * math.log(paper3["q"])
            q_at = math.exp((paper3["trig"] - a) / b) if b != 0 else float("nan")
            print(f" At the paper's q* for run 3 ({paper3['q']:.3f}) the line gives {at:.2f} against the "
                  f"paper's {paper3['trig']:.2f}; it reaches {paper3['trig']:.2f} at q* = {q_at:.4f}.", end="")
        print()
    print()
    rel = os.path.relpath(svg, "docs")
    print(f"(Written by `python3 docs/validation/study/tradeoff.py {argv[1]} {argv[2]} {argv[3]}`; "
          f"the figure: [{rel}]({rel}).)")


if __name__ == "__main__":
    main(sys.argv)
