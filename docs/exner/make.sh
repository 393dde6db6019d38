#!/bin/sh
# Regenerate the figures and tables of docs/exner.md (run from the
# repository root):
#   sh docs/exner/make.sh [SWEEP_DIR]
# Runs the sweep examples/sweeps/exner-check.toml (paper runs 1, 3 and 6,
# Verlet, t_s and T x 0.25: about 30 min per run on one core) unless
# SWEEP_DIR already holds it, then the Exner check of each run with the
# entrainment rate from the events (eq. 19) and from the stationary-to-moving
# transitions, and copies the figures (SVG) and tables here.
set -e
B=${BEDLOAD:-target/release/bedload}
SWEEP=${1:-runs/sweep-exner-check}
HERE=docs/exner
[ -x "$B" ] || cargo build --release
"$B" sweep examples/sweeps/exner-check.toml --jobs 1 --threads 1 --out "$SWEEP"
for rate in events transitions; do
  "$B" exner "$SWEEP" --rate "$rate" --layer-top-d50 0 --bin-d50 0.5 \
    --out "$SWEEP/exner-$rate" > "$HERE/check_$rate.txt"
  cp "$SWEEP/exner-$rate/exner_check.csv" "$HERE/check_$rate.csv"
  for d in "$SWEEP/exner-$rate"/*/; do
    l=$(basename "$d")
    cp "$d/exner_tracers.svg" "$HERE/run-${l}_$rate.svg"
    cp "$d/exner_sensitivity.csv" "$HERE/sensitivity_run-${l}_$rate.csv"
  done
done
# the deeper layer (tops above eta - 1 d50), run 3, transitions
"$B" exner "$SWEEP/3" --rate transitions --layer-top-d50 1 --bin-d50 0.5 \
  --out "$SWEEP/exner-deep-3" > "$HERE/check_deep_run-3.txt"
cp "$SWEEP/exner-deep-3/exner_tracers.svg" "$HERE/run-3_deep_transitions.svg"
# the other closures, run 3, transitions
for c in laplace histogram; do
  "$B" exner "$SWEEP/3" --rate transitions --closure "$c" --layer-top-d50 0 \
    --bin-d50 0.5 --out "$SWEEP/exner-$c-3" > "$HERE/check_${c}_run-3.txt"
done
echo "figures and tables in $HERE"
