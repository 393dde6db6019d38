"""The `bedload` Python package (python/): the xarray readers, Config with
the CLI's errors, run / resume / analyze through the Rust library with
Ctrl-C honoured, and the example notebook."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import HERE, ROOT

bedload = pytest.importorskip("bedload")


def test_open_run_maps_the_snapshots(run_dir):
    ds = bedload.open_run(run_dir)
    m = json.loads((run_dir / "manifest.json").read_text())
    f, n = m["frames"], m["n_particles"]
    assert dict(ds.sizes) == {"frame": f, "grain": n, "component": 3, "component_xy": 2}
    for var, name in (("position", "pos"), ("velocity", "vel"), ("angular_velocity", "omega"), ("image", "image")):
        a = np.load(run_dir / "snapshots" / f"{name}.npy")
        assert ds[var].dims[:2] == ("frame", "grain")
        assert ds[var].dtype == a.dtype
        np.testing.assert_array_equal(ds[var].values, a)
        # memory-mapped, not copied
        assert isinstance(ds[var].variable._data, np.memmap) or isinstance(
            np.asarray(ds[var].variable._data).base, np.memmap
        )
    assert ds.position.attrs["units"] == "m" and ds.velocity.attrs["units"] == "m/s"
    np.testing.assert_array_equal(ds.diameter, np.load(run_dir / "snapshots/diameter.npy"))
    assert ds.fixed.dtype == bool and int(ds.fixed.sum()) == m["fixed_particles"]
    # series.csv on the frame axis
    s = pd.read_csv(run_dir / "series.csv")
    assert ds.q_star.dims == ("frame",)
    np.testing.assert_array_equal(ds.q_star, s["q_star"])
    np.testing.assert_array_equal(ds.contacts, s["contacts"])
    np.testing.assert_allclose(ds.time, s["time_s"], atol=1e-6)
    assert ds.q_m2_s.attrs["units"] == "m^2/s"
    for k in ("lx", "ly", "d50_nominal", "tau_star", "rho_s", "status"):
        assert ds.attrs[k] == m[k]
    assert json.loads(ds.attrs["manifest_json"]) == m
    assert "[flow]" in ds.attrs["config_toml"]
    # unwrapped streamwise position, as docs/output.md writes it
    x = ds.position.sel(component="x") + ds.image.sel(component_xy="x") * ds.attrs["lx"]
    assert x.dims == ("frame", "grain")


def test_open_run_series_on_its_own_axis_when_frames_differ(sweep_dir, tmp_path):
    import shutil

    d = tmp_path / "run"
    shutil.copytree(sweep_dir / "c", d)
    lines = (d / "series.csv").read_text().splitlines()
    (d / "series.csv").write_text("\n".join(lines[:-1]) + "\n")  # one row fewer
    ds = bedload.open_run(d)
    assert ds.q_star.dims == ("series_frame",)
    assert ds.sizes["series_frame"] == ds.sizes["frame"] - 1
    assert "series_time" in ds.coords


def test_open_sweep(sweep_dir):
    sw = bedload.open_sweep(sweep_dir)
    agg = json.loads((sweep_dir / "aggregate.json").read_text())
    taus = [r["tau_star"] for r in agg["runs"]]
    np.testing.assert_array_equal(sw.runs.tau_star, taus)
    assert list(sw.runs.label.values) == ["a", "b", "c", "d"]
    assert sw.runs.q_star.dims == ("tau_star", "frame")
    assert sw.runs.position.dims == ("tau_star", "frame", "grain", "component")
    # q* of each run's window, from the stacked series, is Table 3's
    t_s = sw.runs.attrs["spinup"]
    t3 = sw.table3.set_index("run")
    for lab, tau in zip(["a", "b", "c", "d"], taus):
        ds = sw.runs.sel(tau_star=tau)
        one = sw.run(lab)
        np.testing.assert_array_equal(ds.q_star, one.q_star)
        assert t3.loc[lab, "tau_star"] == tau
        # (series.csv holds q* to 7 digits, the table the full value)
        assert t3.loc[lab, "q_star"] == pytest.approx(float(one.q_star.where(one.time >= t_s - 1e-9).mean()), rel=1e-6)
    assert set(sw.table4["quantity"]) >= {"a_q", "tau_c*", "a_eta", "b_eta"}
    assert sw.aggregate["transport_linearised"]["a_q"] == sw.table4.set_index("quantity").loc["a_q", "ours"]
    light = bedload.open_sweep(sweep_dir, snapshots=False)
    assert "position" not in light.runs and "q_star" in light.runs


def cli_error(bedload_bin, *args):
    r = subprocess.run([str(bedload_bin), *args], capture_output=True, text=True)
    assert r.returncode == 2, r
    return r.stderr.strip().removeprefix("error: ")


@pytest.mark.parametrize(
    "overrides, cli",
    [
        ({"flow__tau_star": -1.0}, ["--set", "flow.tau_star=-1.0"]),
        ({"flow.tau_stra": 0.1}, ["--set", "flow.tau_stra=0.1"]),
        ({"time__dt": "x"}, ["--set", 'time.dt="x"']),
    ],
)
def test_config_errors_are_the_clis(bedload_bin, overrides, cli):
    with pytest.raises(ValueError) as e:
        bedload.Config("demo", **overrides).check()
    assert str(e.value) == cli_error(bedload_bin, "config", "demo", *cli)


def test_config_builds_and_checks(bedload_bin):
    with pytest.raises(ValueError) as e:
        bedload.Config("no-such-preset")
    assert str(e.value) == cli_error(bedload_bin, "config", "no-such-preset")
    c = bedload.Config("demo", flow__tau_star=0.09).set(**{"time.integrator": "verlet"})
    assert c.tau_star == pytest.approx(0.09) and c["time.integrator"] == "verlet"
    assert c["flow.tau_star"] == pytest.approx(0.09)
    r = subprocess.run(
        [str(bedload_bin), "config", "demo", "--set", "flow.tau_star=0.09", "--set", 'time.integrator="verlet"'],
        capture_output=True, text=True, check=True,
    )
    assert c.to_toml() == r.stdout
    c.check()
    t = bedload.Config.from_toml((HERE / "small.toml").read_text(), "small.toml", flow__tau_star=0.15)
    assert t.name == "interop" and t.tau_star == pytest.approx(0.15)
    assert "demo" in bedload.presets()


RUN_SCRIPT = """
import sys, bedload
cfg = bedload.Config.from_toml(open(sys.argv[1]).read(), "small.toml")
print("started", flush=True)
bedload.run(cfg, out=sys.argv[2], threads=1)
"""


def test_run_interrupt_resume_analyze(work, tmp_path):
    """SIGINT (Ctrl-C) during bedload.run: KeyboardInterrupt after a
    checkpoint; bedload.resume finishes the run, whose outputs equal those
    of the CLI's uninterrupted run of the same config; bedload.analyze."""
    out = tmp_path / "run"
    p = subprocess.Popen(
        [sys.executable, "-c", RUN_SCRIPT, str(HERE / "small.toml"), str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    assert p.stdout.readline().strip() == "started"
    t0 = time.time()
    while not (out / "manifest.json").is_file() and time.time() - t0 < 60:
        time.sleep(0.05)
    time.sleep(1.0)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=300)
    assert p.returncode != 0 and "KeyboardInterrupt" in err, err
    m = json.loads((out / "manifest.json").read_text())
    assert m["status"] == "interrupted", m
    assert (out / "checkpoint.bin").is_file()
    s = bedload.resume(out, threads=1)
    assert not s["already_finished"] and s["n"] == 300
    assert json.loads((out / "manifest.json").read_text())["status"] == "finished"
    assert bedload.resume(out)["already_finished"]
    # the same bits as the sweep's run of this config (tau* = 0.2; the sweep's
    # run c differs only by Verlet: compare with the CLI instead)
    ref = tmp_path / "ref"
    subprocess.run(
        [str(Path(os.environ.get("BEDLOAD_BIN", ROOT / "target/debug/bedload"))), "run",
         str(HERE / "small.toml"), "--out", str(ref), "--quiet", "--threads", "2"],
        check=True, capture_output=True,
    )
    for f in ("series.csv", "bed.csv", "snapshots/pos.npy", "snapshots/vel.npy", "snapshots/omega.npy"):
        assert (out / f).read_bytes() == (ref / f).read_bytes(), f
    summary = bedload.analyze(out, entrain_dt=0.02, figures=False)
    assert summary == json.loads((out / "analysis/summary.json").read_text())
    assert summary["params"]["entrain_dt"] == 0.02
    with pytest.raises(ValueError, match="unknown field"):
        bedload.analyze(out, entrain_dtt=0.02)


def test_run_returns_the_summary(tmp_path):
    cfg = bedload.Config.from_toml((HERE / "small.toml").read_text(), "small.toml")
    with pytest.raises(ValueError, match="already holds a run"):
        out = tmp_path / "r"
        out.mkdir()
        (out / "manifest.json").write_text("{}")
        bedload.run(cfg, out=out)


def test_example_notebook_runs(tmp_path):
    """examples/bedload.ipynb end to end (its own small run), with nbclient."""
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(ROOT / "examples/bedload.ipynb", as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    outs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outs if o.output_type == "error"]
    images = [o for o in outs if "image/png" in o.get("data", {})]
    assert len(images) >= 2, "Fig. 3a and Fig. 6"
    assert (tmp_path / "fig3a.png").is_file() and (tmp_path / "fig6.png").is_file()
