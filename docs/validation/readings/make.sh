#!/bin/sh
# The analysis readings table (docs/validation/shortened.md, "Analysis readings (first look, shortened runs)"):
# `bedload analyze --readings` on every run of a sweep, one table per run.
#   sh docs/validation/readings/make.sh SWEEP_DIR
# The committed tables come from the sweep of examples/sweeps/exner-check.toml
# (runs 1, 3, 6; Verlet; t_s = 0.625 s, T = 5 s), made by
#   bedload sweep examples/sweeps/exner-check.toml --jobs 1 --threads 1
set -eu
SWEEP=${1:?usage: make.sh SWEEP_DIR}
B=${BEDLOAD:-target/release/bedload}
OUT=$(dirname "$0")
for run in "$SWEEP"/*/; do
    [ -f "$run/manifest.json" ] || continue
    label=$(basename "$run")
    tmp=$(mktemp -d)
    "$B" analyze "$run" --out "$tmp" --readings --no-figures > /dev/null
    cp "$tmp/readings.csv" "$OUT/run-$label.csv"
    cp "$tmp/readings.md" "$OUT/run-$label.md"
    rm -rf "$tmp"
    echo "run $label -> $OUT/run-$label.md"
done
