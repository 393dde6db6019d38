#!/usr/bin/env python3
"""Write docs/validation/shortened.md (and docs/validation/full/) from the
outputs of the paper-validation sweep and the paper-3 sensitivity sweep:
the earlier shortened study (2026-12-13), which was docs/validation.md
until the full-length study replaced it (docs/validation/study/make.sh).
Those sweeps' run directories are no longer on disk; shortened.md is kept
as that day's record, with its links made relative to docs/validation/.

    python3 docs/validation/make_report.py [--bin target/release/bedload]
        [--sweep runs/sweep-paper-validation]
        [--sensitivity runs/sweep-paper-3-sensitivity]

Run from the repository root after

    bedload sweep examples/sweeps/paper-validation.toml --jobs 2
    bedload sweep examples/sweeps/paper-3-sensitivity.toml --jobs 2

It re-analyses the full-length run 3 over shorter windows and over
consecutive blocks (`bedload analyze --t-start --window --out`, no figures)
to measure the window effect and the block-to-block scatter, copies the
sweep's tables, summaries and figures into docs/validation/full/, and writes
docs/validation.md with every number computed here. The interpretation that
needs a person (likely reasons) is in docs/validation/notes.md, included at
the end. Standard library only.
"""
import argparse
import csv
import json
import math
import os
import shutil
import statistics
import subprocess
import sys

QUANTS = [
    # key, label, getter
    ("q_star", "q*", lambda s: s["transport"]["q_star_mean"]),
    ("eta_mm", "eta (mm)", lambda s: s["bed"]["eta_mm"]),
    ("s_eta_d50", "s_eta/d50", lambda s: s["bed"]["s_eta_d50"]),
    ("z_e_d50", "z~_e/d50", lambda s: s["entrainment"]["z_e_d50"]),
    ("s_e_d50", "s_e/d50", lambda s: s["entrainment"]["s_e_d50"]),
    ("z_e_over_s_eta", "z~_e/s_eta", lambda s: s["entrainment"]["z_e_over_s_eta"]),
]
KEY = {k: (lab, g) for k, lab, g in QUANTS}
# the three quantities for the window and integrator checks
CHECKED = ["q_star", "s_eta_d50", "z_e_d50"]


def load(p):
    with open(p) as f:
        return json.load(f)


def val(s, k):
    try:
        v = KEY[k][1](s)
        return float(v) if v is not None else float("nan")
    except (KeyError, TypeError, ValueError):
        return float("nan")


def fmt(x, nd=4):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    return f"{x:.{nd}g}"


def analyze(bin_, run_dir, t0, window, out):
    """Analysis summary of run_dir over [t0, t0 + window] (cached in out)."""
    sp = os.path.join(out, "summary.json")
    if os.path.isfile(sp):
        s = load(sp)
        p = s.get("params", {})
        if abs(p.get("t_start", -1) - t0) < 1e-9 and abs(p.get("window", -1) - window) < 1e-9:
            return s
    r = subprocess.run(
        [bin_, "analyze", run_dir, "--t-start", repr(t0), "--window", repr(window),
         "--no-figures", "--out", out],
        capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"bedload analyze {run_dir} [{t0}, +{window}] failed:\n{r.stderr}")
    return load(sp)


def blocks(bin_, run_dir, t_first, t_end, length, tag):
    """Analyses of consecutive windows of `length` s from t_first to t_end."""
    out, k = [], 0
    while t_first + (k + 1) * length <= t_end + 1e-9:
        t0 = t_first + k * length
        out.append(analyze(bin_, run_dir, t0, length,
                           os.path.join(run_dir, "analysis-blocks", f"{tag}-{k}")))
        k += 1
    return out


def sd(xs):
    xs = [x for x in xs if not math.isnan(x)]
    return statistics.stdev(xs) if len(xs) >= 2 else float("nan")


def slope_se(x, y):
    """Least-squares slope of y on x and its standard error."""
    n = len(x)
    mx, my = sum(x) / n, sum(y) / n
    sxx = sum((a - mx) ** 2 for a in x)
    b = sum((a - mx) * (c - my) for a, c in zip(x, y)) / sxx
    a0 = my - b * mx
    res = sum((c - a0 - b * a) ** 2 for a, c in zip(x, y))
    se = math.sqrt(res / (n - 2) / sxx) if n > 2 else float("nan")
    return b, se


def hist_moments(path):
    """Skewness and excess kurtosis of a binned bed-height histogram."""
    zs, ws = [], []
    with open(path) as f:
        for r in csv.DictReader(f):
            zs.append(float(r["z_tilde_d50"]))
            ws.append(float(r["count"]))
    n = sum(ws)
    m = sum(z * w for z, w in zip(zs, ws)) / n
    m2 = sum((z - m) ** 2 * w for z, w in zip(zs, ws)) / n
    m3 = sum((z - m) ** 3 * w for z, w in zip(zs, ws)) / n
    m4 = sum((z - m) ** 4 * w for z, w in zip(zs, ws)) / n
    return m3 / m2 ** 1.5, m4 / m2 ** 2 - 3.0


def body(md_path):
    """A generated Markdown file without its top-level title line."""
    with open(md_path) as f:
        lines = f.read().splitlines()
    if lines and lines[0].startswith("# "):
        title = lines[0][2:]
        lines = lines[1:]
    else:
        title = ""
    return title, "\n".join(lines).strip()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", default="target/release/bedload")
    ap.add_argument("--sweep", default="runs/sweep-paper-validation")
    ap.add_argument("--sensitivity", default="runs/sweep-paper-3-sensitivity")
    ap.add_argument("--out", default="docs/validation/shortened.md")
    ap.add_argument("--assets", default="docs/validation/full")
    a = ap.parse_args()
    if not os.path.isfile(a.bin):
        sys.exit(f"{a.bin} not found: run `cargo build --release` first or pass --bin")
    sw, se = a.sweep, a.sensitivity
    run3 = os.path.join(sw, "3")
    for p in (os.path.join(sw, "table3.md"), os.path.join(run3, "analysis", "summary.json")):
        if not os.path.isfile(p):
            sys.exit(f"{p} not found: run the paper-validation sweep first (see --help)")
    os.makedirs(a.assets, exist_ok=True)

    labels = [l for l in ("1", "2", "3", "3a", "3b", "4", "5", "6", "7")
              if os.path.isfile(os.path.join(sw, l, "analysis", "summary.json"))]
    summ = {l: load(os.path.join(sw, l, "analysis", "summary.json")) for l in labels}
    man = {l: load(os.path.join(sw, l, "manifest.json")) for l in labels}
    agg = load(os.path.join(sw, "aggregate.json"))
    paper = {}
    with open(os.path.join(sw, "table3.csv")) as f:
        for r in csv.DictReader(f):
            paper[r["run"]] = r

    # ---- window effect and block scatter on the full-length run 3
    s3 = summ["3"]
    t_full0, t_fullw = s3["params"]["t_start"], s3["params"]["window"]
    t_end = t_full0 + t_fullw
    short_t0, short_w = 1.0, 3.0
    short = analyze(a.bin, run3, short_t0, short_w, os.path.join(run3, "analysis-blocks", "short-1-3"))
    # ---- sensitivity
    sens_labels = ["rk4", "mu-0.3", "mu-0.7", "no-shielding", "tracker-threshold", "seed-2"]
    sens = {}
    for l in sens_labels:
        p = os.path.join(se, l, "analysis", "summary.json")
        if os.path.isfile(p):
            sens[l] = load(p)
    lengths = sorted({3.0} | {float(s["params"]["window"]) for s in sens.values()})
    blk = {L: blocks(a.bin, run3, t_full0, t_end, L, f"L{L:g}") for L in lengths}
    scatter = {L: {k: sd([val(s, k) for s in b]) for k, _, _ in QUANTS} for L, b in blk.items()}
    refs = {}
    for l, s in sens.items():
        t0, w = s["params"]["t_start"], s["params"]["window"]
        refs[(t0, w)] = analyze(a.bin, run3, t0, w,
                                os.path.join(run3, "analysis-blocks", f"ref-{t0:g}-{w:g}"))

    # ---- copy assets
    for f in ("table3.md", "table3.csv", "table4.md", "table4.csv", "aggregate.json",
              "fig4a_q23_vs_tau.png", "fig4b_q_vs_tau.png", "fig7_s_eta_vs_tau.png",
              "fig9_entrainment_vs_excess.png", "sweep.toml"):
        p = os.path.join(sw, f)
        if os.path.isfile(p):
            shutil.copy(p, os.path.join(a.assets, f))
    for l in labels:
        d = os.path.join(a.assets, f"run-{l}")
        os.makedirs(d, exist_ok=True)
        for f in ("summary.json", "fig3a_q_star.png", "fig6_bed_heights.png", "fig8_entrainment.png",
                  "bed_heights_hist.csv", "entrainment_hist.csv", "q_star_series.csv"):
            p = os.path.join(sw, l, "analysis", f)
            if os.path.isfile(p):
                shutil.copy(p, os.path.join(d, f))
        for f in ("manifest.json", "series.csv", "config.toml"):
            shutil.copy(os.path.join(sw, l, f), os.path.join(d, f))
    for l, s in sens.items():
        d = os.path.join(a.assets, "sensitivity", l)
        os.makedirs(d, exist_ok=True)
        for f in ("summary.json",):
            shutil.copy(os.path.join(se, l, "analysis", f), os.path.join(d, f))
        for f in ("manifest.json", "series.csv", "config.toml"):
            shutil.copy(os.path.join(se, l, f), os.path.join(d, f))
    with open(os.path.join(a.assets, "run-3-windows.json"), "w") as f:
        json.dump({
            "full": {k: val(s3, k) for k, _, _ in QUANTS},
            "short_1_3": {k: val(short, k) for k, _, _ in QUANTS},
            "block_scatter": {f"{L:g}": scatter[L] for L in scatter},
            "blocks": {f"{L:g}": [{k: val(s, k) for k, _, _ in QUANTS} for s in b] for L, b in blk.items()},
        }, f, indent=1)

    # ---- write the document
    W = []
    w = W.append
    w("# Validation against the paper\n")
    w("<!-- generated by `python3 docs/validation/make_report.py`; edit notes.md or the script, not this file -->\n")
    w("bedload's reproduction of the study of the paper in `../shared/paper/` "
      "(Tables 3 and 4, Figures 3-9), with every number beside the published one. "
      "Everything below is computed from the runs listed here by "
      "`python3 docs/validation/make_report.py`; the data are in "
      "[`docs/validation/full/`](full/).\n")
    w("## What was run\n")
    w("```sh\ncargo build --release\n"
      "target/release/bedload sweep examples/sweeps/paper-validation.toml --jobs 2\n"
      "target/release/bedload sweep examples/sweeps/paper-3-sensitivity.toml --jobs 2\n"
      "python3 docs/validation/make_report.py\n```\n")
    w("| run | N | tau* | integrator | dt (s) | t_s (s) | T (s) | frames | wall time | program |")
    w("|---|---|---|---|---|---|---|---|---|---|")
    for l in labels:
        m = man[l]
        w(f"| {l} | {m.get('n_particles')} | {m.get('tau_star')} | {m.get('integrator')} | {m.get('dt')} | "
          f"{m.get('spinup')} | {m.get('duration')} | {m.get('frames')} | "
          f"{m.get('wall_seconds', 0) / 60:.0f} min | {m.get('version', '?')} {m.get('git_revision', '')} |")
    w("")
    groups = {}
    for l in labels:
        m = man[l]
        if m.get("duration") != t_fullw:
            groups.setdefault((m.get("spinup"), m.get("duration")), []).append(l)
    short_desc = "; ".join(f"t_s = {a} s, T = {b} s for runs {', '.join(ls)}" for (a, b), ls in sorted(groups.items()))
    w(f"All runs share one settled 3000-grain bed (settled by run 3). Run 3 is "
      f"full length (t_s = {t_full0:g} s, T = {t_fullw:g} s, the paper's); the others "
      f"use shorter windows ({short_desc}) because a full-length run took "
      f"{man['3'].get('wall_seconds', 0) / 60:.0f} min here (sharing the two cores with up to four other runs), and every table and figure made from them "
      f"says so. All use velocity Verlet at the paper's dt = 5 us instead of "
      f"the paper's RK4; the section *Window length* and *Sensitivity* below "
      f"show what both choices change. Runs 3a and 3b (10 000 and 15 000 grains) "
      f"were {'run' if '3a' in labels else 'not run (time)'}.\n")

    t3_title, t3 = body(os.path.join(sw, "table3.md"))
    w("## Table 3: transport and bed-surface statistics\n")
    w(f"Generated by the sweep ({t3_title}).\n")
    w(t3.replace("\n# ", "\n### ") + "\n")
    t4_title, t4 = body(os.path.join(sw, "table4.md"))
    w("## Table 4: fitted dependence on the bed stress\n")
    w(t4 + "\n")

    w("## Figures\n")
    figs = [
        ("run-3/fig3a_q_star.png", "Fig. 3a: q* against time, run 3 (full length)"),
        ("fig4a_q23_vs_tau.png", "Fig. 4a: q*^(2/3) against tau* with the eq. 15 line"),
        ("fig4b_q_vs_tau.png", "Fig. 4b: q* against tau*, with the paper's and Wong et al.'s curves"),
        ("run-3/fig6_bed_heights.png", "Fig. 6: bed-height distribution, run 3, with the Gaussian fit"),
        ("fig7_s_eta_vs_tau.png", "Fig. 7: s_eta against tau*, eq. 18"),
        ("run-3/fig8_entrainment.png", "Fig. 8: entrainment heights, run 3, Gaussian and Laplace fits"),
        ("fig9_entrainment_vs_excess.png", "Fig. 9: entrainment statistics against the excess stress"),
    ]
    for f, cap in figs:
        if os.path.isfile(os.path.join(a.assets, f)):
            w(f"**{cap}**\n\n![{cap}](full/{f})\n")

    w("## Window length (run 3)\n")
    w(f"Run 3 was analysed over its full window [{t_full0:g}, {t_end:g}] s, over the "
      f"short runs' window [{short_t0:g}, {short_t0 + short_w:g}] s, and over consecutive "
      f"blocks of {', '.join(f'{L:g}' for L in lengths)} s after t_s (the block-to-block standard deviation "
      f"is the scatter of a window of that length: the run-to-run scatter the "
      f"issue asks to compare against; the two-seed comparison below gives a "
      f"second estimate).\n")
    w("| quantity | full window | [1, 4] s | difference | scatter of 3-s blocks | blocks | verdict |")
    w("|---|---|---|---|---|---|---|")
    win_ok = {}
    for k in CHECKED + ["eta_mm", "s_e_d50"]:
        lab = KEY[k][0]
        f_, s_ = val(s3, k), val(short, k)
        sc = scatter[3.0][k]
        ok = abs(s_ - f_) <= sc if not math.isnan(sc) else None
        win_ok[k] = ok
        w(f"| {lab} | {fmt(f_)} | {fmt(s_)} | {fmt(s_ - f_, 3)} | {fmt(sc, 3)} | {len(blk[3.0])} | "
          f"{'within scatter' if ok else ('larger than scatter' if ok is False else '–')} |")
    w("")
    w("Block values (3-s blocks from t_s): " + "; ".join(
        f"{KEY[k][0]} " + ", ".join(fmt(val(s, k), 3) for s in blk[3.0]) for k in CHECKED) + ".\n")

    w("## Sensitivity (run 3)\n")
    w("Each variant is run 3 with one change, from the same bed (seed-2 settles "
      "its own), over the window in the table (chosen to fit the session). The "
      "reference is the full-length run 3 analysed over the same window, and the "
      "scatter is the standard deviation of blocks of the same length. "
      "*diff/scatter* above 2 marks a change larger than run-to-run noise.\n")
    w("| variant | window (s) | " + " | ".join(f"{KEY[k][0]} (ref) diff/scatter" for k in CHECKED + ["s_e_d50", "eta_mm"]) + " | events |")
    w("|---|---|" + "---|" * (len(CHECKED) + 2) + "---|")
    sens_flags = {}
    for l in sens_labels:
        if l not in sens:
            w(f"| {l} | not run | " + " | ".join("–" for _ in CHECKED + ["s_e_d50", "eta_mm"]) + " | – |")
            continue
        s = sens[l]
        t0, wl = s["params"]["t_start"], s["params"]["window"]
        ref = refs[(t0, wl)]
        sc = scatter[float(wl)]
        cells = []
        flags = []
        for k in CHECKED + ["s_e_d50", "eta_mm"]:
            v, r = val(s, k), val(ref, k)
            z = (v - r) / sc[k] if sc[k] and not math.isnan(sc[k]) else float("nan")
            flags.append(abs(z) > 2 if not math.isnan(z) else False)
            cells.append(f"{fmt(v, 3)} ({fmt(r, 3)}) {fmt(z, 2)}")
        sens_flags[l] = dict(zip(CHECKED + ["s_e_d50", "eta_mm"], flags))
        w(f"| {l} | [{t0:g}, {t0 + wl:g}] | " + " | ".join(cells) +
          f" | {s['entrainment'].get('events')} |")
    w("")

    # ---- verdicts
    w("## The paper's claims\n")
    fit_labels = [l for l in labels if l not in ("3a", "3b")]
    taus = [val(summ[l], "q_star") * 0 + float(summ[l]["run"]["tau_star"]) for l in fit_labels]
    seta = [val(summ[l], "s_eta_d50") for l in fit_labels]
    se_ = [val(summ[l], "s_e_d50") for l in fit_labels]
    zes = [val(summ[l], "z_e_over_s_eta") for l in fit_labels]
    w("| claim | measure | ours | paper | verdict |")
    w("|---|---|---|---|---|")
    mom = []
    for l in fit_labels:
        p = os.path.join(sw, l, "analysis", "bed_heights_hist.csv")
        if os.path.isfile(p):
            mom.append((l,) + hist_moments(p))
    if mom:
        sk = max(abs(m[1]) for m in mom)
        ku = max(abs(m[2]) for m in mom)
        verdict = ("reproduced" if sk < 0.5 and ku < 1.0 else
                   "approximately (mildly skewed)" if sk < 1.0 and ku < 1.0 else "not reproduced")
        w(f"| bed heights are Gaussian | skewness and excess kurtosis of the binned heights, runs "
          f"{', '.join(m[0] for m in mom)} | skewness {', '.join(f'{m[1]:.2f}' for m in mom)}; "
          f"kurtosis {', '.join(f'{m[2]:.2f}' for m in mom)} | Gaussian fits (Fig. 6) | "
          f"{verdict} (reproduced: all \\|skewness\\| < 0.5 and \\|kurtosis\\| < 1; approximately: \\|skewness\\| < 1) |")
    b, sb = slope_se(taus, seta)
    w(f"| s_eta grows with tau* | slope d(s_eta/d50)/d tau* ± SE | {b:.2f} ± {sb:.2f} | positive (eq. 18, b_eta = 0.29) | "
      f"{'reproduced' if b > 2 * sb else 'not reproduced'} (criterion: slope > 2 SE) |")
    b2, sb2 = slope_se(taus, se_)
    w(f"| s_e does not depend on tau* | slope d(s_e/d50)/d tau* ± SE; mean s_e/d50 | {b2:.2f} ± {sb2:.2f}; "
      f"{statistics.mean(se_):.3f} | about constant, 0.24-0.28 | "
      f"{'reproduced' if abs(b2) <= 2 * sb2 else 'not reproduced'} (criterion: slope within 2 SE of 0) |")
    zabs = [val(summ[l], "z_e_d50") for l in fit_labels]
    b3, sb3 = slope_se(taus, zabs)
    w(f"| the peak entrainment height rises with tau* | slope d(z~_e/d50)/d tau* ± SE (negative: higher) | "
      f"{b3:.2f} ± {sb3:.2f} | rises (z~_e from -0.46 to -0.77 d50) | "
      f"{'reproduced' if b3 < -2 * sb3 else 'not reproduced'} (criterion: slope < -2 SE) |")
    fits = [summ[l]["entrainment"].get("better_fit") for l in fit_labels]
    ng = sum(1 for f_ in fits if f_ == "gaussian")
    w(f"| entrainment heights are Gaussian, not Laplace (eq. 20a) | runs where the Gaussian fits better | "
      f"{ng} of {len(fits)} | all | {'reproduced' if ng == len(fits) else ('mostly' if ng > len(fits) / 2 else 'not reproduced')} |")
    mz = statistics.mean(zes)
    w(f"| peak entrainment about 2 s_eta above the mean bed | mean z~_e/s_eta over the runs | {mz:.2f} "
      f"(range {min(zes):.2f} to {max(zes):.2f}) | -1.55 to -2.18 | "
      f"{'reproduced' if -2.5 <= mz <= -1.5 else 'not reproduced'} (criterion: mean in [-2.5, -1.5]) |")
    if "3a" in labels or "3b" in labels:
        w("| thicker beds (3a, 3b) give the same statistics | see Table 3 | | | see Table 3 |")
    else:
        w("| thicker beds (3a, 3b) give the same statistics | – | not run | same as run 3 | not tested (time) |")
    w("")
    w(f"Brownlie's reference Shields number for these grains: {agg.get('brownlie_tau_c', float('nan')):.4f} "
      f"(Re_p = {agg.get('re_p', float('nan')):.0f}).\n")

    # keep the section that `bedload report` (docs/validation/make.sh) writes
    if os.path.isfile(a.out):
        with open(a.out) as f:
            old = f.read().split("\n")
        begin = [i for i, l in enumerate(old) if l.startswith("## Reproduced or not")]
        endm = [i for i, l in enumerate(old) if l.startswith("<!-- END generated by `bedload report`")]
        if begin and endm and endm[0] > begin[0]:
            w("\n".join(old[begin[0]:endm[0] + 1]) + "\n")
    notes = os.path.join(os.path.dirname(os.path.abspath(__file__)), "notes.md")
    if os.path.isfile(notes):
        with open(notes) as f:
            w(f.read().strip() + "\n")
    with open(a.out, "w") as f:
        f.write("\n".join(W) + "\n")
    print(f"wrote {a.out} and {a.assets}/")


if __name__ == "__main__":
    main()
