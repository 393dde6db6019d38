"""bedload's fits (src/analysis/stats) redone with scipy.optimize.curve_fit
on the same data: eq. 15 (linearised and non-linear), eq. 18 and the
Gaussian of the bed-surface heights, to 1e-6 relative."""

import json

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import curve_fit

REL = 1e-6
TIGHT = dict(ftol=1e-15, xtol=1e-15, gtol=1e-15, maxfev=100000)


@pytest.fixture(scope="module")
def agg(sweep_dir):
    return json.loads((sweep_dir / "aggregate.json").read_text())


def fitted(agg):
    rows = [r for r in agg["runs"] if r["in_fits"]]
    assert len(rows) == 4
    tau = np.array([r["tau_star"] for r in rows])
    q = np.array([r["q_star"] for r in rows])
    s = np.array([r["s_eta_d50"] for r in rows])
    return tau, q, s


def test_eq15_linearised(agg):
    tau, q, _ = fitted(agg)
    (m, b), _ = curve_fit(lambda t, m, b: m * t + b, tau, q ** (2 / 3), **TIGHT)
    f = agg["transport_linearised"]
    assert f["method"] == "linearised" and f["n"] == 4
    assert m**1.5 == pytest.approx(f["a_q"], rel=REL)
    # tau_c* may lie near 0 (here -3e-4), where -b/m loses the relative
    # precision of b: 1e-6 of the stresses fitted, as in the non-linear test
    assert -b / m == pytest.approx(f["tau_c"], rel=REL, abs=REL * tau.mean())


def test_eq15_nonlinear(agg):
    tau, q, _ = fitted(agg)
    lin = agg["transport_linearised"]

    def eq15(t, a, tc):
        return a * np.clip(t - tc, 0, None) ** 1.5

    (a, tc), cov = curve_fit(eq15, tau, q, p0=[lin["a_q"], lin["tau_c"]], **TIGHT)
    f = agg["transport_nonlinear"]
    assert a == pytest.approx(f["a_q"], rel=REL)
    # tau_c* may lie near 0, where a relative tolerance means nothing: 1e-6
    # of the tau* it is subtracted from
    assert tc == pytest.approx(f["tau_c"], rel=REL, abs=REL * tau.mean())
    # and bedload's minimum is no worse than scipy's
    ssr = lambda p: ((q - eq15(tau, *p)) ** 2).sum()  # noqa: E731
    assert ssr([f["a_q"], f["tau_c"]]) <= ssr([a, tc]) * (1 + 1e-9)
    se = np.sqrt(np.diag(cov))
    assert se[0] == pytest.approx(f["se_a_q"], rel=1e-4)
    assert se[1] == pytest.approx(f["se_tau_c"], rel=1e-4)


def test_eq18(agg):
    tau, _, s = fitted(agg)
    f = agg["roughness"]
    tc = f["tau_c"]
    assert tc == agg["transport_linearised"]["tau_c"]
    keep = tau > tc
    (la, b), _ = curve_fit(lambda x, la, b: la + b * x, np.log(tau[keep] - tc), np.log(s[keep]), **TIGHT)
    assert np.exp(la) == pytest.approx(f["a"], rel=REL)
    assert b == pytest.approx(f["b"], rel=REL)


def test_table4_holds_the_fits(sweep_dir, agg):
    t4 = pd.read_csv(sweep_dir / "table4.csv").set_index("quantity")
    assert t4.loc["a_q", "ours"] == agg["transport_linearised"]["a_q"]
    assert t4.loc["tau_c*", "ours"] == agg["transport_linearised"]["tau_c"]
    assert t4.loc["a_q", "ours_nonlinear"] == agg["transport_nonlinear"]["a_q"]
    assert t4.loc["a_eta", "ours"] == agg["roughness"]["a"]
    assert t4.loc["b_eta", "ours"] == agg["roughness"]["b"]


def gaussian(x, mu, sd):
    return np.exp(-0.5 * ((x - mu) / sd) ** 2) / (sd * np.sqrt(2 * np.pi))


@pytest.mark.parametrize("label", ["a", "b", "c", "d"])
def test_bed_height_gaussian(sweep_dir, label):
    s = json.loads((sweep_dir / label / "analysis/summary.json").read_text())
    h = s["bed"]["histogram"]
    g = s["bed"]["gaussian"]
    x = h["lo"] + (np.arange(len(h["density"])) + 0.5) * h["width"]
    y = np.array(h["density"])
    # the same data in the CSV beside it
    csv = pd.read_csv(sweep_dir / label / "analysis/bed_heights_hist.csv")
    np.testing.assert_allclose(csv["z_tilde_m"], x, rtol=1e-12)
    np.testing.assert_array_equal(csv["density_per_m"], y)
    w = y / y.sum()
    mu0 = (x * w).sum()
    p0 = [mu0, np.sqrt(((x - mu0) ** 2 * w).sum())]
    (mu, sd), _ = curve_fit(gaussian, x, y, p0=p0, **TIGHT)
    # a mean near 0 (heights are about the mean bed): relative to the spread
    assert mu == pytest.approx(g["mean"], rel=REL, abs=REL * abs(sd))
    assert abs(sd) == pytest.approx(g["std"], rel=REL)
    np.testing.assert_allclose(csv["gauss_fit_per_m"], gaussian(x, g["mean"], g["std"]), rtol=1e-9)
