#!/bin/sh
# Keep a finished sweep's analysis outputs in the repository, run by run, so
# that a study longer than one working session accumulates (the snapshots
# stay out of git; the analysis is what the report reads):
#   sh docs/validation/study/collect.sh SWEEP_DIR [DEST]
# e.g. sh docs/validation/study/collect.sh runs/sweep-paper-full
# For each finished run of SWEEP_DIR not yet in DEST (default
# docs/validation/study/NAME, NAME the sweep directory's name without its
# "sweep-" prefix) it runs `bedload analyze RUN --readings` and copies
# manifest.json, config.toml and analysis/ (summary.json with the intervals,
# the CSVs, the readings table, Figs. 3a, 6 and 8 as PNG) to DEST/LABEL/, and the
# settled bed.csv of a run that settled its own (the bed the other runs of
# the sweep, and the readings sweep, start from). DEST is
# then a sweep directory that `bedload report DEST` reads without the
# snapshots, and docs/validation/make.sh DEST regenerates docs/validation.md
# from it. Needs target/release/bedload (cargo build --release) or $BEDLOAD.
set -eu
SWEEP=${1:?usage: collect.sh SWEEP_DIR [DEST]}
B=${BEDLOAD:-target/release/bedload}
name=$(basename "$SWEEP"); name=${name#sweep-}
DEST=${2:-$(dirname "$0")/$name}
[ -x "$B" ] || { echo "collect.sh: $B not found: cargo build --release, or set BEDLOAD" >&2; exit 2; }
mkdir -p "$DEST"
for run in "$SWEEP"/*/; do
    run=${run%/}; l=$(basename "$run")
    [ -f "$run/manifest.json" ] || continue
    grep -q '"status": "finished"' "$run/manifest.json" || { echo "run $l: not finished, skipped"; continue; }
    if [ -f "$DEST/$l/analysis/summary.json" ] && cmp -s "$run/manifest.json" "$DEST/$l/manifest.json"; then
        echo "run $l: already collected"; continue
    fi
    # a run collected elsewhere and copied in for the sweep to keep (the
    # number-weighted run 3 of paper-full-number): no snapshots to analyse
    [ -f "$run/snapshots/time.npy" ] || { echo "run $l: no snapshots here (collected elsewhere?), skipped"; continue; }
    echo "run $l: analysing"
    "$B" analyze "$run" --readings > /dev/null
    rm -rf "$DEST/$l"; mkdir -p "$DEST/$l/analysis"
    cp "$run/manifest.json" "$run/config.toml" "$DEST/$l/"
    # a bed the run settled itself is the shared bed of later runs and sweeps
    if grep -q '"bed_source": "fill"' "$run/manifest.json" && [ -f "$run/bed.csv" ]; then
        cp "$run/bed.csv" "$DEST/$l/"
    fi
    # the outputs of the analysis, without the SVG twins of the PNG figures
    # and without the one-frame picture of the bed (fig5_frame, bed_frame.csv:
    # a snapshot, not a statistic)
    for f in "$run"/analysis/*; do
        case $f in *.svg | */fig5_frame.* | */bed_frame.csv) continue ;; esac
        cp "$f" "$DEST/$l/analysis/"
    done
    echo "run $l: collected into $DEST/$l"
done
# and each run's statistics over consecutive 5-s windows of its statistics
# window (summaries only): the scatter from window to window, against the
# bootstrap's (docs/validation.md, "The full-length study")
for run in "$SWEEP"/*/; do
    run=${run%/}; l=$(basename "$run")
    [ -f "$DEST/$l/analysis/summary.json" ] && [ -f "$run/snapshots/time.npy" ] || continue
    [ -d "$DEST/$l/windows" ] && continue
    starts=$(python3 -c "
import json; m = json.load(open('$run/manifest.json'))
t, T = m['spinup'], m['duration']
print(' '.join(f'{t + 5 * k:g}' for k in range(int(T // 5 + 1e-9))))")
    for t in $starts; do
        "$B" analyze "$run" --t-start "$t" --window 5 --no-figures --out "$DEST/$l/windows/t$t" > /dev/null
        # the summary is what is kept
        find "$DEST/$l/windows/t$t" -type f ! -name summary.json -delete
    done
    echo "run $l: 5-s windows from t = $(echo $starts | tr ' ' ','): $DEST/$l/windows/"
done
