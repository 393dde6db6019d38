"""Reading run and sweep directories into xarray / pandas (docs/output.md).

Pure Python on top of numpy, pandas and xarray; the snapshots are
memory-mapped (``numpy.load(..., mmap_mode="r")``), never copied.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Optional

import numpy as np
import pandas as pd
import xarray as xr

from . import _native

#: Units of the Dataset variables (SI; "1" = dimensionless, a count or a flag).
UNITS = {
    "time": "s",
    "position": "m",
    "velocity": "m/s",
    "angular_velocity": "rad/s",
    "image": "1",
    "diameter": "m",
    "fixed": "1",
    "time_s": "s",
    "q_m2_s": "m^2/s",
    "q_star": "1",
    "z_bed_m": "m",
    "moving": "1",
    "kinetic_energy_j": "J",
    "max_overlap_d50": "1",
    "contacts": "1",
}

_LONG_NAMES = {
    "position": "grain centre, wrapped into [0, Lx) x [0, Ly)",
    "velocity": "grain velocity",
    "angular_velocity": "grain angular velocity",
    "image": "periodic image counters: unwrapped x = x + image_x Lx (y likewise)",
    "diameter": "grain diameter",
    "fixed": "fixed (roughness) grain",
    "q_m2_s": "transport rate per unit width, eq. 12",
    "q_star": "Einstein number, eq. 13",
    "z_bed_m": "bed level of the tracker",
    "moving": "grains with u_x > u_th (eq. 17)",
    "kinetic_energy_j": "translational + rotational kinetic energy",
    "max_overlap_d50": "largest contact overlap / d50",
    "contacts": "touching pairs",
}


def _load(path: Path, mmap: bool):
    """A .npy file, memory-mapped when it holds data (numpy cannot map an
    empty array)."""
    a = np.load(path, mmap_mode="r" if mmap else None)
    if mmap and a.size == 0:
        a = np.load(path)
    return a


def _attrs(name: str) -> dict:
    a = {"units": UNITS[name]}
    if name in _LONG_NAMES:
        a["long_name"] = _LONG_NAMES[name]
    return a


def _manifest_attrs(m: dict) -> dict:
    """The manifest's scalar entries as attributes (None left out: netCDF
    has no null), plus the whole manifest as JSON text."""
    out = {}
    for k, v in m.items():
        if v is None:
            continue
        if isinstance(v, bool):
            v = int(v)
        if isinstance(v, (int, float, str)):
            out[k] = v
        else:
            out[k] = json.dumps(v)
    out["manifest_json"] = json.dumps(m)
    return out


def open_run(path, mmap: bool = True) -> xr.Dataset:
    """A run directory as an ``xarray.Dataset``.

    Variables (dimensions ``frame``, ``grain``, ``component`` = x, y, z and
    ``component_xy`` = x, y; SI units in each variable's ``units``):

    - ``position``, ``velocity``, ``angular_velocity``: (frame, grain,
      component), memory-mapped from ``snapshots/pos.npy``, ``vel.npy``,
      ``omega.npy`` (f4 or f8 as ``output.precision`` says);
    - ``image``: (frame, grain, component_xy), i4 periodic image counters;
    - ``diameter``, ``fixed``: (grain,);
    - the ``series.csv`` columns (``time_s``, ``q_m2_s``, ``q_star``,
      ``z_bed_m``, ``moving``, ``kinetic_energy_j``, ``max_overlap_d50``,
      ``contacts``) on the ``frame`` axis when the series has one row per
      snapshot frame at the same times (the normal case); otherwise (a run
      with ``output.snapshots = false``, or read while it is writing, when
      the two may differ by a frame) on their own ``series_frame`` axis with
      their own ``series_time`` coordinate.

    Coordinates: ``time`` (s since flow start, on ``frame``), ``grain``
    (the particle id, 0..N-1), ``component``, ``component_xy``.
    Attributes: every scalar entry of ``manifest.json`` (lx, ly, d50_nominal,
    rho_s, rho_f, g, tau_star, ...; SI), ``manifest_json`` (the whole
    manifest), ``config_toml`` (the resolved config) and ``run_dir``.
    """
    p = Path(path)
    mpath = p / "manifest.json"
    if not mpath.is_file():
        raise ValueError(f"{p} is not a run directory: it has no manifest.json")
    manifest = json.loads(mpath.read_text())
    snap = p / "snapshots"
    data_vars: Dict[str, tuple] = {}
    coords: Dict[str, object] = {
        "component": ("component", ["x", "y", "z"]),
        "component_xy": ("component_xy", ["x", "y"]),
    }
    time = None
    if (snap / "time.npy").is_file():
        time = np.load(snap / "time.npy")
        frames = len(time)
        coords["time"] = ("frame", time, _attrs("time"))
        for var, f in [("position", "pos"), ("velocity", "vel"), ("angular_velocity", "omega")]:
            fp = snap / f"{f}.npy"
            if fp.is_file():
                a = _load(fp, mmap)[:frames]
                data_vars[var] = (("frame", "grain", "component"), a, _attrs(var))
        fp = snap / "image.npy"
        if fp.is_file():
            a = _load(fp, mmap)[:frames]
            data_vars["image"] = (("frame", "grain", "component_xy"), a, _attrs("image"))
        if (snap / "diameter.npy").is_file():
            data_vars["diameter"] = (("grain",), np.load(snap / "diameter.npy"), _attrs("diameter"))
        if (snap / "fixed.npy").is_file():
            fixed = np.load(snap / "fixed.npy").astype(bool)
            data_vars["fixed"] = (("grain",), fixed, _attrs("fixed"))
        n = manifest.get("n_particles")
        if n is not None:
            coords["grain"] = ("grain", np.arange(n))
    spath = p / "series.csv"
    if spath.is_file():
        series = _native.read_series_csv(str(spath))
        t = series["time_s"]
        same = (
            time is not None
            and len(t) == len(time)
            and np.allclose(t, time, rtol=0, atol=1e-6)
        )
        dim = "frame" if same else "series_frame"
        if not same:
            coords["series_time"] = ("series_frame", t, _attrs("time"))
        for k, v in series.items():
            data_vars[k] = ((dim,), v, _attrs(k))
    attrs = _manifest_attrs(manifest)
    attrs["run_dir"] = str(p)
    cpath = p / "config.toml"
    if cpath.is_file():
        attrs["config_toml"] = cpath.read_text()
    return xr.Dataset(data_vars=data_vars, coords=coords, attrs=attrs)


@dataclass
class Sweep:
    """A sweep directory (``bedload sweep``): its runs and its tables."""

    #: The runs along a ``tau_star`` dimension (see :func:`open_sweep`).
    runs: xr.Dataset
    #: ``table3.csv``: per-run bed-surface statistics beside the paper's Table 3.
    table3: Optional[pd.DataFrame]
    #: ``table4.csv``: the fitted constants of eqs. 15 and 18 beside Table 4.
    table4: Optional[pd.DataFrame]
    #: ``aggregate.json`` (fits with full precision, warnings), or None.
    aggregate: Optional[dict]
    #: Run label -> run directory.
    dirs: Dict[str, Path] = field(default_factory=dict)

    def run(self, label: str) -> xr.Dataset:
        """One run of the sweep as :func:`open_run` reads it."""
        return open_run(self.dirs[label])


def _sweep_labels(p: Path, aggregate: Optional[dict]):
    if aggregate and aggregate.get("runs"):
        return [r["label"] for r in aggregate["runs"]]
    rec = p / "sweep.json"
    if rec.is_file():
        return [r["label"] for r in json.loads(rec.read_text()).get("runs", [])]
    return sorted(d.name for d in p.iterdir() if (d / "manifest.json").is_file())


def open_sweep(path, snapshots: bool = True) -> Sweep:
    """A sweep directory: every run (``open_run``) stacked along a new
    ``tau_star`` dimension (coordinate: each run's tau* from its manifest;
    ``label`` gives the run's label on the same axis), plus Tables 3 and 4
    as DataFrames and ``aggregate.json``.

    Runs of different lengths are padded with NaN to the longest (the
    ``time`` coordinate then becomes per run). Stacking copies the
    snapshots into memory; ``snapshots=False`` stacks only the series,
    diameters and fixed flags (``Sweep.run(label)`` still maps one run's
    snapshots). Run attributes that differ between runs (status, seed,
    tau_star, ...) are left out of the stacked Dataset's attributes; each
    run keeps its own in ``Sweep.run(label).attrs``.
    """
    p = Path(path)
    if not p.is_dir():
        raise ValueError(f"sweep directory {p} does not exist")
    agg_path = p / "aggregate.json"
    aggregate = json.loads(agg_path.read_text()) if agg_path.is_file() else None
    labels = _sweep_labels(p, aggregate)
    dirs = {lab: p / lab for lab in labels if (p / lab / "manifest.json").is_file()}
    if not dirs:
        raise ValueError(f"{p} is not a sweep directory: it holds no run directories")
    sets = []
    taus = []
    for lab, d in dirs.items():
        ds = open_run(d)
        if not snapshots:
            ds = ds.drop_vars(
                [v for v in ("position", "velocity", "angular_velocity", "image") if v in ds]
            )
        taus.append(float(ds.attrs["tau_star"]))
        ds = ds.reset_coords("time") if "time" in ds.coords else ds
        sets.append(ds.expand_dims(label=[lab]).squeeze("label", drop=False))
    runs = xr.concat(
        sets,
        dim=pd.Index(taus, name="tau_star"),
        join="outer",
        combine_attrs="drop_conflicts",
        coords="different",
        compat="equals",
    )
    runs = runs.set_coords([c for c in ("time", "label") if c in runs])
    tables = {}
    for t in ("table3", "table4"):
        f = p / f"{t}.csv"
        tables[t] = pd.read_csv(f, dtype={"run": str}) if f.is_file() else None
    return Sweep(runs, tables["table3"], tables["table4"], aggregate, dirs)
