#!/usr/bin/env python3
"""The hiding tables of docs/validation.md, "Grain mixtures": a bimodal mix
against each of its classes alone at the same bed shear stress, compared as
a trend with the Wilcock & Crowe (2003) hiding function.

    python3 docs/validation/mixture/make.py --mix DIR --coarse DIR --fine DIR
        --tag NAME [--window T] [--bin target/release/bedload]

`--mix` is the mix run (with classes `coarse` and `fine`), `--coarse` and
`--fine` the classes alone (make.sh gives the runs of
examples/sweeps/mixture-hiding.toml). Every run is analysed over
[t_s, t_s + T] (T = `--window`, else the run's duration) and over 5
consecutive blocks of it (`bedload analyze --t-start --window --out`, no
figures) for the block-to-block standard error. Writes hiding-NAME.md and
hiding-NAME.csv next to this script. Standard library only.

Measures (SI; tau0, u_tau and g are the same in all three runs):
  q_i   transport of class i, m^2/s (mix: its part of eq. 12; alone: q)
  F_i   surface fraction of class i (mix: measured; alone: 1)
  W*_i  = (s - 1) g q_i / (F_i u_tau^3), Wilcock & Crowe's transport
  M_i   = W*_i(mix) / W*_i(alone): < 1 the class is less mobile in the mix
Wilcock & Crowe: tau_ri / tau_rm = (D_i / D_sm)^b, b = 0.67 / (1 + exp(1.5 -
D_i / D_sm)), tau_rm = tau*_rm (s - 1) rho_f g D_sm with tau*_rm = 0.036 (no
sand on the surface), D_sm = sum F_i D_i; alone, tau_ri = tau*_rm (s - 1)
rho_f g D_i. Their transport function W*(phi), phi = tau / tau_ri, gives the
predicted M_i = W*(phi_mix) / W*(phi_alone).
"""
import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import tempfile

BLOCKS = 5


def wc_w(phi):
    """Wilcock & Crowe (2003) eq. 7: W* of phi = tau / tau_ri."""
    if phi < 1.35:
        return 0.002 * phi ** 7.5
    return 14.0 * (1.0 - 0.894 / math.sqrt(phi)) ** 4.5


def analyze(bin_, run, t0, t, out):
    subprocess.run([bin_, "analyze", run, "--t-start", str(t0), "--window", str(t),
                    "--out", out, "--no-figures"], check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def w_star(s, q, f):
    r = s["run"]
    return (r["s"] - 1.0) * r["g"] * q / (f * r["u_tau"] ** 3)


def class_q(s, name):
    """q_i (m^2/s) and F_i of class `name` of a mix summary."""
    r = s["run"]
    scale = math.sqrt((r["s"] - 1.0) * r["g"] * r["d50"]) * r["d50"]
    c = next(c for c in s["classes"]["classes"] if c["name"] == name)
    return c["q_star_mean"] * scale, c["surface_fraction"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mix", required=True)
    ap.add_argument("--coarse", required=True)
    ap.add_argument("--fine", required=True)
    ap.add_argument("--tag", required=True)
    ap.add_argument("--window", type=float)
    ap.add_argument("--bin", default="target/release/bedload")
    a = ap.parse_args()
    here = os.path.dirname(os.path.abspath(__file__))
    runs = {"mix": a.mix, "coarse": a.coarse, "fine": a.fine}
    full = {}
    blocks = {}
    for label, run in runs.items():
        with open(os.path.join(run, "manifest.json")) as f:
            m = json.load(f)
        t0, t = m["spinup"], a.window or m["duration"]
        with tempfile.TemporaryDirectory() as tmp:
            full[label] = analyze(a.bin, run, t0, t, os.path.join(tmp, "all"))
            blocks[label] = [analyze(a.bin, run, t0 + k * t / BLOCKS, t / BLOCKS,
                                     os.path.join(tmp, str(k))) for k in range(BLOCKS)]
    mix = full["mix"]
    tau0 = mix["run"]["tau0"]
    s1g = (mix["run"]["s"] - 1.0) * mix["run"]["rho_f"] * mix["run"]["g"]
    d = {c["name"]: c["d50"] for c in mix["classes"]["classes"]}
    d_sm = mix["classes"]["surface_mean_diameter"]
    rows = []
    for name in ("coarse", "fine"):
        q_mix, f_mix = class_q(mix, name)
        w_mix = w_star(mix, q_mix, f_mix)
        # block values: W* of each block of each run (F_i of the block)
        wb_mix = [w_star(b, *class_q(b, name)) for b in blocks["mix"]]
        alone = full[name]
        q_alone = alone["transport"]["q_mean"]
        w_alone = w_star(alone, q_alone, 1.0)
        wb_alone = [w_star(b, b["transport"]["q_mean"], 1.0) for b in blocks[name]]
        se = lambda v: statistics.stdev(v) / math.sqrt(len(v))
        se_mix, se_alone = se(wb_mix), se(wb_alone)
        m = w_mix / w_alone
        se_m = m * math.hypot(se_mix / w_mix, se_alone / w_alone)
        x = d[name] / d_sm
        b = 0.67 / (1.0 + math.exp(1.5 - x))
        tau_rm = 0.036 * s1g * d_sm
        tau_ri_mix = tau_rm * x ** b
        tau_ri_alone = 0.036 * s1g * d[name]
        phi_mix, phi_alone = tau0 / tau_ri_mix, tau0 / tau_ri_alone
        m_wc = wc_w(phi_mix) / wc_w(phi_alone)
        rows.append({
            "class": name, "d_mm": d[name] * 1e3, "F_mix": f_mix,
            "q_mix": q_mix, "q_alone": q_alone,
            "W_mix": w_mix, "W_mix_se": se_mix, "W_alone": w_alone, "W_alone_se": se_alone,
            "M": m, "M_se": se_m,
            "D_i_over_D_sm": x, "b": b, "tau_ri_over_tau_rm": x ** b,
            "tau_ri_mix_over_alone": tau_ri_mix / tau_ri_alone,
            "phi_mix": phi_mix, "phi_alone": phi_alone, "M_wc": m_wc,
        })
    with open(os.path.join(here, f"hiding-{a.tag}.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    out = []
    note = mix.get("scale_note")
    out.append(f"tau0 = {tau0:.2f} Pa, u_tau = {mix['run']['u_tau']:.4f} m/s in all three runs; "
               f"D_sm = {d_sm * 1e3:.3f} mm (measured surface fractions); "
               f"{'marked: ' + note if note else ''}; standard errors from {BLOCKS} blocks of "
               f"{(full['mix']['transport']['last_time'] - full['mix']['transport']['first_time']) / BLOCKS:.2g} s.\n")
    out.append("| class | D_i (mm) | F_i in the mix | W*_i mix | W*_i alone | M_i = mix/alone | "
               "W&C D_i/D_sm | b | tau_ri/tau_rm | tau_ri mix/alone | W&C M_i |")
    out.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        out.append(f"| {r['class']} | {r['d_mm']:.2f} | {r['F_mix']:.3f} | {r['W_mix']:.3f} ± {r['W_mix_se']:.3f} | "
                   f"{r['W_alone']:.3f} ± {r['W_alone_se']:.3f} | {r['M']:.2f} ± {r['M_se']:.2f} | "
                   f"{r['D_i_over_D_sm']:.3f} | {r['b']:.3f} | {r['tau_ri_over_tau_rm']:.3f} | "
                   f"{r['tau_ri_mix_over_alone']:.3f} | {r['M_wc']:.2f} |")
    for label in ("mix", "coarse", "fine"):
        s = full[label]
        out.append("")
        out.append(f"- `{label}` ({os.path.basename(os.path.normpath(runs[label]))}; window {s['transport']['first_time']:g}-{s['transport']['last_time']:g} s): N = {s['run']['n_particles']}, nominal d50 = {s['run']['d50'] * 1e3:.3f} mm, "
                   f"tau* = {s['run']['tau_star']:.4f}, q* = {s['transport']['q_star_mean']:.4f}, "
                   f"q = {s['transport']['q_mean']:.3e} m^2/s, {s['entrainment']['events']} entrainment events")
        if label == "mix":
            for c in s["classes"]["classes"]:
                out.append(f"  - class `{c['name']}`: volume fraction {c['volume_fraction']:.3f}, "
                           f"q*_i = {c['q_star_mean']:.4f} ({c['q_star_share']:.2f} of q*), "
                           f"F_i = {c['surface_fraction']:.3f}, {c['events']} events")
    with open(os.path.join(here, f"hiding-{a.tag}.md"), "w") as f:
        f.write("\n".join(out) + "\n")
    print("\n".join(out))


if __name__ == "__main__":
    main()
