"""bedload's outputs read by the readers people use: numpy (the documented
shapes, the README's q* one-liner), VTK's XML reader (what ParaView uses),
OVITO's LAMMPS readers, zlib and PIL for the figures."""

import contextlib
import io
import json
import re
import struct
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, bedload

#: One unit in the last place of a float32, relative.
F32_ULP = 2.0**-23


def manifest(run):
    return json.loads((run / "manifest.json").read_text())


def series(run):
    import pandas as pd

    return pd.read_csv(run / "series.csv", comment="#")


def snapshots(run):
    """time, pos, vel, omega, image, diameter, fixed of a run, loaded."""
    names = ("time", "pos", "vel", "omega", "image", "diameter", "fixed")
    return [np.load(run / "snapshots" / f"{n}.npy") for n in names]


# ---------------------------------------------------------------- numpy


def documented_snapshots():
    """The snapshot table of docs/output.md: file -> (dtypes, shape text)."""
    text = (ROOT / "docs/output.md").read_text()
    sec = text.split("## Snapshots")[1].split("\n## ")[0]
    rows = re.findall(r"^\| `(\w+\.npy)` \| ([^|]+) \| \(([^)]*)\) \|([^\n]*)", sec, re.M)
    assert len(rows) == 8, rows
    out = {}
    for name, dtype, shape, note in rows:
        # class.npy: only for a bed with grain classes (none in these runs)
        if "only for a bed with grain classes" in note:
            assert name == "class.npy", name
            continue
        dtypes = {d for d in ("f4", "f8", "i4", "u1") if d in dtype}
        out[name] = (dtypes, shape)
    return out


def test_numpy_loads_every_snapshot_with_the_documented_shapes(run_dir):
    m = manifest(run_dir)
    # a one-material run writes every documented snapshot but class.npy
    assert not (run_dir / "snapshots/class.npy").exists()
    n = m["n_particles"]
    f = len(np.load(run_dir / "snapshots/time.npy"))
    assert f == m["frames"] == len(series(run_dir)) == 7
    prec = "f4" if run_dir.name == "d" else "f8"
    for name, (dtypes, shape) in documented_snapshots().items():
        a = np.load(run_dir / "snapshots" / name, mmap_mode="r")
        want = tuple(eval(shape, {"F": f, "N": n}) if "," in shape else (eval(shape, {"F": f, "N": n}),))
        assert a.shape == want, (name, a.shape, want)
        assert a.dtype.str[1:] in dtypes, (name, a.dtype)
        if name in ("pos.npy", "vel.npy", "omega.npy"):
            assert a.dtype.str[1:] == prec
        assert a.dtype.byteorder in ("<", "|", "=")
        assert np.isfinite(np.asarray(a, dtype=float)).all()


def q_star_one_liner(doc):
    text = (ROOT / doc).read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    code = [b for b in blocks if "d50_nominal" in b]
    assert len(code) == 1, f"the q* one-liner of {doc}"
    return code[0]


@pytest.mark.parametrize("doc", ["README.md", "docs/output.md"])
def test_readme_q_star_one_liner_equals_the_series(run_dir, doc):
    code = q_star_one_liner(doc).replace('"runs/demo', f'"{run_dir}')
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(code, {})
    got = float(out.getvalue())
    want = series(run_dir)["q_star"].iloc[-1]
    # series.csv holds 7 significant digits; f32 velocities give ~1e-7
    assert got == pytest.approx(want, rel=2e-6), (got, want)
    # and every frame, by the same formula
    m = manifest(run_dir)
    vel = np.load(run_dir / "snapshots/vel.npy", mmap_mode="r")
    d = np.load(run_dir / "snapshots/diameter.npy")
    q = (np.pi / 6 * d**3 * vel[:, :, 0]).sum(axis=1) / (m["lx"] * m["ly"])
    s = m["rho_s"] / m["rho_f"]
    qs = q / (np.sqrt((s - 1) * m["g"] * m["d50_nominal"]) * m["d50_nominal"])
    np.testing.assert_allclose(qs, series(run_dir)["q_star"], rtol=2e-6, atol=1e-12)


# ---------------------------------------------------------------- VTK


@pytest.mark.parametrize("flags", [[], ["--f32"], ["--ascii"]])
def test_vtk_xml_reader_loads_every_frame(run_dir, bedload_bin, tmp_path, flags):
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy

    out = tmp_path / "vtk"
    bedload(bedload_bin, "export", "vtk", run_dir, "--out", out, *flags)
    pvd = ET.parse(out / "run.pvd").getroot()
    sets = pvd.findall("./Collection/DataSet")
    time, pos, vel, omega, _, d, fixed = snapshots(run_dir)
    assert len(sets) == len(time)
    for k, ds in enumerate(sets):
        assert float(ds.get("timestep")) == time[k]
        text = (out / ds.get("file")).read_bytes()
        if "--ascii" not in flags:
            assert b'format="appended"' in text and b'encoding="raw"' in text
            assert b'format="ascii"' not in text
        r = vtk.vtkXMLPolyDataReader()
        r.SetFileName(str(out / ds.get("file")))
        r.Update()
        assert r.GetErrorCode() == 0
        poly = r.GetOutput()
        assert poly.GetNumberOfPoints() == len(d)
        assert poly.GetNumberOfVerts() == len(d)
        pd_ = poly.GetPointData()
        radius = vtk_to_numpy(pd_.GetArray("radius"))
        pts = vtk_to_numpy(poly.GetPoints().GetData())
        v = vtk_to_numpy(pd_.GetArray("velocity"))
        w = vtk_to_numpy(pd_.GetArray("angular_velocity"))
        # Float32 with --f32; else Float64, exact (f32 snapshots widened)
        ty = np.float32 if "--f32" in flags else np.float64
        assert radius.dtype == ty and pts.dtype == ty
        np.testing.assert_array_equal(radius, (d / 2).astype(ty))
        np.testing.assert_array_equal(pts, pos[k].astype(ty))
        np.testing.assert_array_equal(v, vel[k].astype(ty))
        np.testing.assert_array_equal(w, omega[k].astype(ty))
        np.testing.assert_array_equal(vtk_to_numpy(pd_.GetArray("fixed")), fixed)
        np.testing.assert_array_equal(vtk_to_numpy(pd_.GetArray("id")), np.arange(len(d)))


def test_binary_vtp_is_smaller_than_ascii(run_dir, bedload_bin, tmp_path):
    sizes = {}
    for flags in ([], ["--f32"], ["--ascii"]):
        out = tmp_path / ("x".join(flags) or "bin")
        bedload(bedload_bin, "export", "vtk", run_dir, "--out", out, *flags)
        sizes[tuple(flags)] = (out / "frame_00000.vtp").stat().st_size
    n = manifest(run_dir)["n_particles"]
    # f64: 11 numbers of 8 bytes (position, radius, diameter, velocity, omega) + 2 bytes + 3 ints of 4 bytes per grain
    assert sizes[()] == pytest.approx(n * (11 * 8 + 2 + 12), abs=4096)
    assert sizes[("--f32",)] < 0.6 * sizes[()]
    assert sizes[()] < 0.6 * sizes[("--ascii",)]


# ---------------------------------------------------------------- OVITO


def test_ovito_reads_the_lammps_dump(run_dir, bedload_bin, tmp_path):
    from ovito.io import import_file

    dump = tmp_path / "run.dump"
    bedload(bedload_bin, "export", "lammps", run_dir, "--out", dump)
    m = manifest(run_dir)
    n = m["n_particles"]
    time, pos, vel, omega, image, d, fixed = snapshots(run_dir)
    pipe = import_file(str(dump))
    assert pipe.source.num_frames == len(pos)
    for k in range(len(pos)):
        data = pipe.compute(k)
        p = data.particles
        assert p.count == n
        order = np.argsort(np.asarray(p["Particle Identifier"]))
        np.testing.assert_array_equal(np.asarray(p["Particle Identifier"])[order], np.arange(1, n + 1))
        cell = np.asarray(data.cell[...])
        assert tuple(data.cell.pbc) == (True, True, False)
        assert cell[0, 0] == m["lx"] and cell[1, 1] == m["ly"]
        assert cell[0, 3] == 0 and cell[1, 3] == 0
        zlo, zhi = cell[2, 3], cell[2, 3] + cell[2, 2]
        assert zlo <= 0 and zhi == pytest.approx((pos[k, :, 2] + d / 2).max(), rel=1e-12)
        # OVITO keeps radii as float32; its fast number parser may land one
        # ulp from the nearest value of the shortest round-trip decimals
        # bedload writes (f32 snapshots in their f32 form)
        np.testing.assert_allclose(np.asarray(p["Radius"])[order], d / 2, rtol=F32_ULP)
        for prop, a in (("Position", pos), ("Velocity", vel), ("Angular Velocity", omega)):
            got = np.asarray(p[prop])[order].astype(a.dtype)
            np.testing.assert_allclose(got, a[k], rtol=2 * np.finfo(a.dtype).eps, atol=1e-300)
        img = np.asarray(p["Periodic Image"])[order]
        np.testing.assert_array_equal(img[:, :2], image[k])
        np.testing.assert_array_equal(img[:, 2], 0)
        np.testing.assert_array_equal(np.asarray(p["Particle Type"])[order], np.where(fixed == 1, 2, 1))
        assert data.attributes["Timestep"] == round(time[k] / m["dt"])


def test_ovito_reads_the_lammps_data_file(sweep_dir, bedload_bin, tmp_path):
    import pandas as pd
    from ovito.io import import_file

    run = sweep_dir / "c"
    out = tmp_path / "bed.data"
    bedload(bedload_bin, "export", "lammps-data", run, "--out", out, "--zhi", "0.3")
    bed = pd.read_csv(run / "bed.csv")
    m = manifest(run)
    data = import_file(str(out), atom_style="sphere").compute()
    p = data.particles
    assert p.count == len(bed)
    order = np.argsort(np.asarray(p["Particle Identifier"]))
    cell = np.asarray(data.cell[...])
    assert (cell[0, 0], cell[1, 1], cell[2, 2]) == (m["lx"], m["ly"], 0.3)
    np.testing.assert_allclose(np.asarray(p["Radius"])[order], bed["d"].to_numpy() / 2, rtol=F32_ULP)
    x = np.asarray(p["Position"])[order]
    ulp = 2 * np.finfo(float).eps
    np.testing.assert_allclose(x[:, 0], np.mod(bed["x"].to_numpy(), m["lx"]), rtol=ulp)
    np.testing.assert_allclose(x[:, 2], bed["z"].to_numpy(), rtol=ulp)
    np.testing.assert_array_equal(np.asarray(p["Particle Type"])[order], np.where(bed["fixed"] == 1, 2, 1))
    v = np.asarray(p["Velocity"])[order]
    mobile = bed["fixed"].to_numpy() == 0
    np.testing.assert_allclose(v[mobile], bed[["vx", "vy", "vz"]].to_numpy()[mobile], rtol=ulp)
    np.testing.assert_array_equal(v[~mobile], 0)


# ---------------------------------------------------------------- figures


def png_chunks(b: bytes):
    assert b[:8] == b"\x89PNG\r\n\x1a\n"
    i = 8
    while i < len(b):
        (n,) = struct.unpack(">I", b[i : i + 4])
        kind, data = b[i + 4 : i + 8], b[i + 8 : i + 8 + n]
        (crc,) = struct.unpack(">I", b[i + 8 + n : i + 12 + n])
        assert zlib.crc32(kind + data) == crc, kind
        yield kind, data
        i += 12 + n


def test_zlib_and_pil_decode_every_figure(sweep_dir):
    from PIL import Image

    pngs = sorted(sweep_dir.rglob("*.png"))
    # Figs. 4a, 4b, 7, 9 and per run Figs. 3a, 5, 6 (8 when it has events)
    assert len(pngs) >= 4 + 4 * 3, pngs
    for f in pngs:
        b = f.read_bytes()
        chunks = list(png_chunks(b))
        ihdr = chunks[0][1]
        w, h, depth, color = struct.unpack(">IIBB", ihdr[:10])
        channels = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}[color]
        raw = zlib.decompress(b"".join(d for k, d in chunks if k == b"IDAT"))
        assert len(raw) == h * (1 + (w * channels * depth + 7) // 8), f
        assert chunks[-1][0] == b"IEND"
        with Image.open(f) as im:
            im.load()
            assert im.size == (w, h)
            assert np.asarray(im).std() > 0, f"{f} is blank"
    for f in sorted(sweep_dir.rglob("*.svg")):
        root = ET.parse(f).getroot()
        assert root.tag.endswith("svg"), f
