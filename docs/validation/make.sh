#!/bin/sh
# docs/validation.md's generated section (between its BEGIN and END marker
# lines), from a finished sweep, by one command:
#   sh docs/validation/make.sh SWEEP_DIR [WORK_DIR]
# e.g. sh docs/validation/make.sh /work/study/sweep-paper-full
# Re-analyses every run of SWEEP_DIR into WORK_DIR (default: a temporary
# directory; the sweep directory is only read), with the block-bootstrap
# intervals and the analysis readings, aggregates them, and writes the
# report (Tables 3 and 4 beside the paper's with intervals, Figs. 3a, 4a,
# 4b, 6, 7, 8, 9, the readings tables, a verdict per claim) into
# docs/validation.md; the figures, tables and summaries it links go to
# docs/validation/report/. The hand-written parts of docs/validation.md are
# left as they are. Needs target/release/bedload (cargo build --release) or
# $BEDLOAD. Extra analysis options: $REPORT_ARGS (e.g. "--t-start 2.5").
set -eu
SWEEP=${1:?usage: make.sh SWEEP_DIR [WORK_DIR]}
B=${BEDLOAD:-target/release/bedload}
HERE=$(dirname "$0")
DOC="$HERE/../validation.md"
ASSETS="$HERE/report"
if [ $# -ge 2 ]; then WORK=$2; else WORK=$(mktemp -d); trap 'rm -rf "$WORK"' EXIT; fi
[ -x "$B" ] || { echo "make.sh: $B not found: cargo build --release, or set BEDLOAD" >&2; exit 2; }
rm -rf "$ASSETS"
# shellcheck disable=SC2086
"$B" report "$SWEEP" --analyze --out "$WORK" --doc "$DOC" --assets "$ASSETS" ${REPORT_ARGS:-}
# the readings tables also as files beside the report (as readings/make.sh writes them)
for d in "$WORK"/run-*/; do
    [ -f "$d/readings.md" ] || continue
    l=$(basename "$d")
    cp "$d/readings.md" "$ASSETS/$l-readings.md"
    cp "$d/readings.csv" "$ASSETS/$l-readings.csv"
done
