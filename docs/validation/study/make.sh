#!/bin/sh
# Everything docs/validation.md shows of the full-length study, from the
# collected runs in this folder, by one command (from the repository root):
#   sh docs/validation/study/make.sh
# 1. the generated report (Tables 3 and 4 with intervals, the figures, the
#    analysis readings tables, a verdict per claim) of the study at the
#    defaults, paper-full-sieve-threshold/ (docs/validation/make.sh), and the
#    same report of the study at the former defaults (tracker on u_x < u_f,
#    lengths in nominal d50), paper-full-number/, into
#    docs/validation/report-number/report.md, and of the study with grain
#    sizes by volume, paper-full/ (the default until 2026-12-20), into
#    docs/validation/report-volume/report.md;
# 2. the two realisations of runs 1, 3 and 7 (replicas.py);
# 3. every run's 5-s windows against its bootstrap (windows.py), Table 2's
#    runs by volume, the readings, Table 2's runs at the former defaults
#    and at the defaults, the readings around the defaults;
# 4. the physics readings and additions on run 3 (paper-3-readings/), in
#    units of the bootstrap error and of the run-to-run scatter
#    (effects.py; the replicas: the seed-2 run, a second bed, and
#    realisation A), and against the paper's values for run 3;
# 5. the bed thickness of runs 3, 3a and 3b against both readings of the
#    grain sizes (bed_heights.py);
# 6. the readings around the default: the number-* runs of
#    paper-3-readings/ against the run number-weighting (effects.py);
# 7. the study at the default grain sizes (by number, paper-full-number/)
#    beside the same runs by volume and the paper (number_study.py);
# 8. the study at the defaults, Table 2 with the two untuned readings that
#    reproduced run 3 (paper-full-sieve-threshold/), beside the former
#    defaults and the paper (combination.py);
# 9. the readings around the defaults (paper-3-readings-defaults/) against
#    run 3 at the defaults (effects.py);
# 10. the peak entrainment height against q* over every run on the
#    number-weighted bed, beside the paper's, with its figure
#    docs/validation/tradeoff.svg (tradeoff.py).
# Each table goes between its `<!-- BEGIN study:NAME` and `<!-- END
# study:NAME -->` lines. Needs target/release/bedload or $BEDLOAD.
set -eu
S=docs/validation/study
DOC=docs/validation.md
[ -f "$DOC" ] || { echo "study/make.sh: run it from the repository root" >&2; exit 2; }
sh docs/validation/make.sh "$S/paper-full-sieve-threshold"
B=${BEDLOAD:-target/release/bedload}
for pair in report-number=paper-full-number report-volume=paper-full; do
    OUT=docs/validation/${pair%%=*}
    rm -rf "$OUT"
    "$B" report "$S/${pair#*=}" --out "$OUT" > /dev/null
    rm -f "$OUT"/*.svg
done
python3 "$S/replicas.py" "$S/replica-5998111.json" "$S/paper-full" | python3 "$S/insert.py" replicas "$DOC"
{ python3 "$S/windows.py" "$S/paper-full"; echo; echo "The readings of run 3 (paper-3-readings/):"; echo; python3 "$S/windows.py" "$S/paper-3-readings"
    echo; echo "The study at the default grain sizes with the former tracker and lengths (paper-full-number/):"; echo; python3 "$S/windows.py" "$S/paper-full-number"
    echo; echo "The study at the defaults (paper-full-sieve-threshold/):"; echo; python3 "$S/windows.py" "$S/paper-full-sieve-threshold"
    if [ -d "$S/paper-3-readings-defaults" ]; then
        echo; echo "The readings around the defaults (paper-3-readings-defaults/):"; echo; python3 "$S/windows.py" "$S/paper-3-readings-defaults"
    fi; } | python3 "$S/insert.py" windows "$DOC"
# the readings in the order of the sweep file; two are replicas of run 3,
# other realisations of the same physics: seed-2 (another bed) and
# frames-10ms (frames every 10 ms, which changes the bits: docs/analysis.md)
REPLICAS="seed-2 frames-10ms"
set --
REP=
for l in $(sed -n 's/^label = "\(.*\)"/\1/p' examples/sweeps/paper-3-readings.toml); do
    [ -f "$S/paper-3-readings/$l/analysis/summary.json" ] || continue
    case " $REPLICAS " in
    *" $l "*) REP="$REP --replica $l=$S/paper-3-readings/$l" ;;
    *) set -- "$@" "$S/paper-3-readings/$l" ;;
    esac
done
# shellcheck disable=SC2086
python3 "$S/effects.py" "$S/paper-full/3" "$@" $REP --pairs "$S/replica-5998111.json=$S/paper-full" \
    --paper docs/validation/report-number/table3.csv \
    | python3 "$S/insert.py" readings "$DOC"
# the readings around the default (grain sizes by number since
# 2026-12-20): the number-* runs against the run number-weighting
set --
for l in $(sed -n 's/^label = "\(number-.*\)"/\1/p' examples/sweeps/paper-3-readings.toml); do
    [ "$l" = number-weighting ] && continue
    [ -f "$S/paper-3-readings/$l/analysis/summary.json" ] && set -- "$@" "$S/paper-3-readings/$l"
done
# the run-to-run scatter from the same five pairs as above (relative, so
# the pairs by volume count): realisation A against B of runs 1, 3 and 7,
# and seed-2 and frames-10ms against run 3
python3 "$S/effects.py" "$S/paper-3-readings/number-weighting" "$@" --pairs "$S/replica-5998111.json=$S/paper-full" \
    --pair "$S/paper-3-readings/seed-2=$S/paper-full/3" --pair "$S/paper-3-readings/frames-10ms=$S/paper-full/3" \
    --paper docs/validation/report-number/table3.csv --paper-run 3 \
    | python3 "$S/insert.py" readings-number "$DOC"
python3 "$S/bed_heights.py" "$S" | python3 "$S/insert.py" bed-heights "$DOC"
python3 "$S/number_study.py" "$S" | python3 "$S/insert.py" number-study "$DOC"
python3 "$S/combination.py" "$S" paper-full-sieve-threshold | python3 "$S/insert.py" sieve-threshold "$DOC"
# the readings around the defaults (since 2026-12-22): the runs of
# examples/sweeps/paper-3-readings-defaults.toml against run 3 of the study
# at the defaults, in units of the same sigma_d (the five pairs above) as
# every other table of the page; two of them are other realisations of
# run 3 (replica: the defaults themselves; seed-2: another bed), rows here
# that test that sigma_d rather than pairs that change it
set --
for l in $(sed -n 's/^label = "\(.*\)"/\1/p' examples/sweeps/paper-3-readings-defaults.toml); do
    d="$S/paper-3-readings-defaults/$l"
    [ -f "$d/analysis/summary.json" ] && set -- "$@" "$d"
done
python3 "$S/effects.py" "$S/paper-full-sieve-threshold/3" "$@" --pairs "$S/replica-5998111.json=$S/paper-full" \
    --pair "$S/paper-3-readings/seed-2=$S/paper-full/3" --pair "$S/paper-3-readings/frames-10ms=$S/paper-full/3" \
    --paper docs/validation/report-number/table3.csv \
    | python3 "$S/insert.py" readings-defaults "$DOC"
python3 "$S/tradeoff.py" "$S" docs/validation/report-number/table3.csv docs/validation/tradeoff.svg \
    | python3 "$S/insert.py" tradeoff "$DOC"
echo "docs/validation.md: the generated report and the study's tables (replicas, windows, readings) rewritten"
