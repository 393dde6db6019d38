"""The scripts of docs/validation/study/ that compute numbers, not just
tables: their fits recover known parameters from synthetic data."""
import importlib.util
from pathlib import Path

import pytest

STUDY = Path(__file__).resolve().parents[2] / "docs" / "validation" / "study"


def load(name):
    spec = importlib.util.spec_from_file_location(name, STUDY / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_number_study_fit_recovers_eq15():
    # q* = a_q (tau* - tau_c*)^1.5 exactly, at the paper's tau* of runs 1-7:
    # the least-squares line through q*^(2/3) is exact, so a_q and tau_c*
    # come back to rounding
    fit = load("number_study").fit
    a_q, tau_c = 2.59, 0.051
    taus = [0.1193, 0.1052, 0.1044, 0.0915, 0.0908, 0.0844, 0.0757]
    got = fit([(t, a_q * (t - tau_c) ** 1.5) for t in taus])
    assert got == pytest.approx((a_q, tau_c), rel=1e-9)
    # the transport of a bed that needs a higher stress to move (tau_c*
    # 0.065) at half the rate (a_q / 2): both recovered, not the paper's
    got = fit([(t, 1.295 * (t - 0.065) ** 1.5) for t in taus])
    assert got == pytest.approx((1.295, 0.065), rel=1e-9)
    # fewer than three runs: no fit
    assert fit([(0.1, 0.01), (0.12, 0.02)]) is None


def test_number_study_fit_recovers_eq18():
    # s_eta/d50 = a_eta (tau* - 0.051)^b_eta exactly: the log-log line is
    # exact, so the paper's 0.84 and 0.29 come back to rounding
    fit = load("number_study").fit_eq18
    taus = [0.1193, 0.1052, 0.1044, 0.0915, 0.0908, 0.0844, 0.0757]
    got = fit([(t, 0.84 * (t - 0.051) ** 0.29) for t in taus])
    assert got == pytest.approx((0.84, 0.29), rel=1e-9)
    # a flatter law is recovered as flatter, at another tau_c* as asked
    got = fit([(t, 0.6 * (t - 0.06) ** 0.2) for t in taus], tau_c=0.06)
    assert got == pytest.approx((0.6, 0.2), rel=1e-9)
    # a run at or below tau_c* has no excess stress to take the log of
    assert fit([(0.05, 0.3), (0.1, 0.35), (0.12, 0.4)]) is None
    assert fit([(0.1, 0.3), (0.12, 0.35)]) is None


def _run(tmp, name, values, se=1e-4, events=100):
    """A collected run: analysis/summary.json with the six quantities."""
    import json

    d = tmp / name
    (d / "analysis").mkdir(parents=True)
    iv = {k: {"estimate": v, "se": se, "lo": v - 2 * se, "hi": v + 2 * se} for k, v in values.items()}
    (d / "analysis" / "summary.json").write_text(
        json.dumps({"intervals": iv, "entrainment": {"events": events}})
    )
    return str(d)


def test_effects_scales_the_scatter_by_the_paper_value(tmp_path, capsys):
    # Two pairs of realisations that differ by 10% of their mean in every
    # quantity: sigma_d is 10% of a value, one run's scatter 10% / sqrt 2.
    # Against the paper's 0.033, a run at 0.036 is 0.003 / (0.1 * 0.033 /
    # sqrt 2) = 1.29 one-run scatters off, whatever the reference's level
    # (0.02 here, which would give 2.1 and call it not reproduced).
    eff = load("effects")
    keys = ["q_star", "eta_mm", "s_eta_d50", "z_e_d50", "s_e_d50", "z_e_over_s_eta"]
    vals = lambda q: {k: (q if k == "q_star" else 1.0) for k in keys}  # noqa: E731
    ref = _run(tmp_path, "ref", vals(0.02))
    run = _run(tmp_path, "reading", vals(0.036))
    # (2.1 - 1.9) / 2 = 0.1 and (1.05 - 0.95) / 1 = 0.1
    pa, pb = _run(tmp_path, "pa", {k: 2.1 for k in keys}), _run(tmp_path, "pb", {k: 1.9 for k in keys})
    qa, qb = _run(tmp_path, "qa", {k: 1.05 for k in keys}), _run(tmp_path, "qb", {k: 0.95 for k in keys})
    t3 = tmp_path / "table3.csv"
    t3.write_text("run," + ",".join(k + "_paper" for k in keys) + "\n3,0.033,1,1,1,1,1\n")
    assert eff.main([ref, run, "--pair", f"{pa}={pb}", "--pair", f"{qa}={qb}",
                     "--paper", str(t3), "--paper-run", "3"]) == 0
    out = capsys.readouterr().out
    row = [l for l in out.splitlines() if l.startswith("| reading |")][-1]
    assert "+9.1% (+1.3)" in row, row
    # and the effect against the reference in units of sigma_d at the
    # reference's level: (0.036 - 0.02) / (0.1 * 0.02) = 8.0
    row = [l for l in out.splitlines() if l.startswith("| reading |")][-2]
    assert "**+8.0**" in row, row


def test_combination_closeness_by_hand():
    # 10% above and 20% below the paper: rms sqrt((0.01 + 0.04) / 2) =
    # 0.1581, mean -5%; a column on the paper's values is 0 and 0
    closeness = load("combination").closeness
    assert closeness([(1.1, 1.0), (0.8, 1.0)]) == pytest.approx((0.158114, -0.05), rel=1e-5)
    assert closeness([(0.033, 0.033), (-1.95, -1.95)]) == (0.0, 0.0)
    # a negative paper value (z~_e/s_eta): 1.1 times the paper's -2 is +10%
    assert closeness([(-2.2, -2.0)]) == pytest.approx((0.1, 0.1))


def test_tradeoff_line_recovers_a_known_curve():
    # peaks exactly on z = a + b ln q*: the fit returns a and b, rms 0
    line = load("tradeoff").line
    import math

    qs = [0.007, 0.018, 0.026, 0.037, 0.052, 0.094, 0.185]
    pts = [{"q": q, "trig": 1.16 + 0.773 * math.log(q)} for q in qs]
    a, b, rms, n = line(pts, "trig")
    assert (a, b) == pytest.approx((1.16, 0.773), rel=1e-12)
    assert rms == pytest.approx(0.0, abs=1e-12) and n == 7
    # residuals of +-0.1 alternating about the line, at x symmetric about
    # their mean: the line is unchanged and the rms residual is
    # 0.1 sqrt(n / (n - 2)) (n - 2 degrees of freedom)
    xs = [-4.0, -3.0, -2.0, -1.0]
    pts = [{"q": math.exp(x), "trig": 0.5 - 0.4 * x + e} for x, e in zip(xs, [0.1, -0.1, -0.1, 0.1])]
    a, b, rms, n = line(pts, "trig")
    assert (a, b) == pytest.approx((0.5, -0.4), abs=1e-12)
    assert rms == pytest.approx(0.1 * math.sqrt(4 / 2), rel=1e-12)
    # a run without the reading (None) is left out; fewer than three: no line
    pts = [{"q": 0.01, "last": None}, {"q": 0.02, "last": -1.0}, {"q": 0.03, "last": -1.2}]
    assert line(pts, "last") is None
