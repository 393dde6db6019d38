#!/usr/bin/env bash
# What the re-sort of a flowing bed (neighbor.resort_every) regains on a
# million grains (docs/performance.md, "The re-sort at rebuilds"): the
# 3000-grain bench bed tiled 18 x 18 (972 000 grains) in bedload's slab
# order, the same bed worn down (bench/wear_bed.py: a third of the grains
# trade rows, as a third changed slab over run 2 of the study; and all of
# them, a random order), each benched as it is and with a re-sort at the
# start of every repetition (`bedload bench --resort-every STEPS`, its cost
# counted). One thread, velocity Verlet, the full fluid model, medians of
# ROUNDS alternating rounds. Needs the beds of bench/scaling.sh (run it
# first, or this script tiles them the same way).
#   bench/resort.sh            (env: ROUNDS=3, STEPS=60, BIN)
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${ROUNDS:-3}
STEPS=${STEPS:-60}
if [ -z "${BIN:-}" ]; then cargo build --release --quiet; BIN=target/release/bedload; fi
T=target/scaling/order-1
base=$T/bed-972000.csv
[ -f "$base" ] || { python3 bench/tile_bed.py bench/bed-3000.csv 0.35 0.085 18 18 "$base.tiled" &&
  python3 bench/order_bed.py "$base.tiled" 6.3 1.53 1 "$base" && rm "$base.tiled"; }
[ -f $T/bed-972000-worn33.csv ] || python3 bench/wear_bed.py "$base" 0.33 1 $T/bed-972000-worn33.csv
[ -f $T/bed-972000-random.csv ] || python3 bench/wear_bed.py "$base" 1 1 $T/bed-972000-random.csv
cases=("slabs:$base:0" "worn33:$T/bed-972000-worn33.csv:0" "worn33+resort:$T/bed-972000-worn33.csv:$STEPS"
  "random:$T/bed-972000-random.csv:0" "random+resort:$T/bed-972000-random.csv:$STEPS")
declare -A rate
for r in $(seq 1 "$ROUNDS"); do
  for c in "${cases[@]}"; do
    IFS=: read -r label bed every <<<"$c"
    out=$("$BIN" bench --bed "$bed" --set domain.lx=6.3 --set domain.ly=1.53 --threads 1 \
      --integrators verlet --fluid on --steps "$STEPS" --reps 1 --warmup 20 --resort-every "$every" 2>&1)
    v=$(awk '$1 == "verlet" { print $4 }' <<<"$out")
    rate[$label]+="$v "
    echo "  round $r: $label: $v particle-steps/s"
  done
done
for c in "${cases[@]}"; do
  IFS=: read -r label _ _ <<<"$c"
  python3 -c "
import statistics as s
v = [float(x) for x in '${rate[$label]}'.split()]
print(f'$label: median {s.median(v):.3e} particle-steps/s ({\" \".join(f\"{x:.2e}\" for x in v)})')"
done
