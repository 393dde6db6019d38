#!/bin/sh
# docs/validation.md's generated section (between its BEGIN and END marker
# lines), from a finished sweep, by one command:
#   sh docs/validation/make.sh SWEEP_DIR [WORK_DIR]
# e.g. sh docs/validation/make.sh docs/validation/study/paper-full
# SWEEP_DIR is either a sweep's own directory (with the snapshots) or the
# analysis outputs collected from it by docs/validation/study/collect.sh
# (no snapshots: the runs' summaries are read as they are). In the first
# case it re-analyses every run of SWEEP_DIR into WORK_DIR (default: a temporary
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
ANALYZE=--analyze
ls "$SWEEP"/*/snapshots/time.npy > /dev/null 2>&1 || ANALYZE=
# shellcheck disable=SC2086
"$B" report "$SWEEP" $ANALYZE --out "$WORK" --doc "$DOC" --assets "$ASSETS" ${REPORT_ARGS:-}
# the readings tables also as files beside the report (as readings/make.sh writes them)
for d in "$WORK"/run-*/ "$SWEEP"/*/analysis/; do
    [ -f "$d/readings.md" ] || continue
    case $d in "$WORK"/*) l=$(basename "$d") ;; *) l=run-$(basename "$(dirname "$d")") ;; esac
    cp "$d/readings.md" "$ASSETS/$l-readings.md"
    cp "$d/readings.csv" "$ASSETS/$l-readings.csv"
done
