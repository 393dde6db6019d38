"""Shared data of the interop tests (tests/interop.sh runs them): one small
sweep made once per session with the bedload binary ($BEDLOAD_BIN, else
target/debug/bedload as `cargo test` leaves it, else target/release)."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


def _binary() -> Path:
    env = os.environ.get("BEDLOAD_BIN")
    if env:
        return Path(env).resolve()
    for p in (ROOT / "target/debug/bedload", ROOT / "target/release/bedload"):
        if p.is_file():
            return p
    pytest.exit("no bedload binary: build it or set BEDLOAD_BIN", returncode=2)


@pytest.fixture(scope="session")
def bedload_bin() -> Path:
    return _binary()


def bedload(bin_path, *args, cwd=None) -> subprocess.CompletedProcess:
    """Run the bedload binary; fail the test on a non-zero exit."""
    r = subprocess.run([str(bin_path), *map(str, args)], cwd=cwd, capture_output=True, text=True)
    assert r.returncode == 0, f"bedload {args} failed ({r.returncode}):\n{r.stderr}"
    return r


@pytest.fixture(scope="session")
def work(tmp_path_factory) -> Path:
    d = os.environ.get("BEDLOAD_INTEROP_DIR")
    if d:
        p = Path(d)
        p.mkdir(parents=True, exist_ok=True)
        return p
    return tmp_path_factory.mktemp("interop")


@pytest.fixture(scope="session")
def sweep_dir(work, bedload_bin) -> Path:
    """Four runs (tau* = 0.12 ... 0.25; run d in f32) on one bed, analysed."""
    for f in ("small.toml", "sweep.toml"):
        shutil.copy(HERE / f, work / f)
    if not (work / "sw" / "aggregate.json").is_file():
        bedload(bedload_bin, "sweep", "sweep.toml", "--out", "sw", "--threads", "2",
                "--entrain-dt", "0.02", cwd=work)
    return work / "sw"


@pytest.fixture(scope="session", params=["c", "d"])
def run_dir(request, sweep_dir) -> Path:
    """Run c (f64 snapshots) and run d (f32 snapshots)."""
    return sweep_dir / request.param
