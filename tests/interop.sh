#!/usr/bin/env bash
# Interop tests (tests/interop/): bedload's outputs read by the real readers
# (numpy, xarray, pandas, VTK's XML reader, OVITO, scipy's curve_fit, zlib,
# PIL), the Python package python/ (built with maturin and installed with
# pip) and the example notebook examples/bedload.ipynb (nbclient).
#
#   bash tests/interop.sh        # .ci/run calls it after `cargo test`
#
# Installs the PyPI wheels of tests/interop/requirements.txt into a virtual
# environment ($INTEROP_VENV, default target/interop-venv; about 3 min the
# first time, seconds after), builds the binary and the package with the
# `interop` profile (Cargo.toml: optimised, no LTO; they share the library's
# build), and runs pytest on tests/interop (about 2-3 min: one small sweep,
# one run interrupted and resumed, the notebook's run).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${INTEROP_VENV:-target/interop-venv}
t0=$SECONDS
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
export PATH="$(cd "$VENV" && pwd)/bin:$PATH"   # maturin, for pip's --no-build-isolation
"$VENV/bin/pip" install -q --disable-pip-version-check -r tests/interop/requirements.txt
echo "interop: Python packages ready ($((SECONDS - t0)) s)"
cargo build --profile interop --bin bedload --quiet
MATURIN_PEP517_ARGS="--profile interop" "$VENV/bin/pip" install -q --disable-pip-version-check \
  --no-build-isolation --force-reinstall --no-deps ./python
echo "interop: bedload binary and Python package built ($((SECONDS - t0)) s)"
BEDLOAD_BIN="$PWD/target/interop/bedload" "$VENV/bin/python" -m pytest tests/interop -q -p no:cacheprovider
echo "interop: done in $((SECONDS - t0)) s"
