#!/usr/bin/env bash
# Cost against N (docs/performance.md): the settled 3000-grain bed tiled
# 1x1, 2x2, 6x6 and 18x18 in x and y (3000, 12000, 108000 and 972000
# grains; same depth; TILES sets the tilings; each bed, the 3000-grain one
# too, renumbered in bedload's default order, slabs one cell thick along x
# (bench/order_bed.py ... 1; ORDER=0 for one Morton curve instead)), one
# thread, velocity Verlet with the full fluid model. The sizes are alternated
# ROUNDS times; prints the median particle-steps/s of each, its ratio to the
# 3000-grain rate, and the peak memory per grain (RSS of the whole process).
#   bench/scaling.sh            (env: ROUNDS=3, PSTEPS=6e7 particle-steps per run,
#                                TILES="2 6 18", BIN)
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${ROUNDS:-3}
ORDER=${ORDER:-1}
PSTEPS=${PSTEPS:-60000000}
TILES=${TILES:-2 6 18}
if [ -z "${BIN:-}" ]; then cargo build --release --quiet; BIN=target/release/bedload; fi
mkdir -p target/scaling/order-$ORDER
T=target/scaling/order-$ORDER
[ -f $T/bed-3000.csv ] || python3 bench/order_bed.py bench/bed-3000.csv 0.35 0.085 "$ORDER" $T/bed-3000.csv
beds=("$T/bed-3000.csv 0.35 0.085")
for k in $TILES; do
  f=$T/bed-$((3000 * k * k)).csv
  # tiled, then renumbered as bedload numbers a bed it settles itself
  # (settle.order = "slabs"; ORDER=0: "morton")
  [ -f "$f" ] || { python3 bench/tile_bed.py bench/bed-3000.csv 0.35 0.085 $k $k "$f.tiled" &&
    python3 bench/order_bed.py "$f.tiled" "$(python3 -c "print(0.35 * $k)")" "$(python3 -c "print(0.085 * $k)")" "$ORDER" "$f" &&
    rm "$f.tiled"; }
  beds+=("$f $(python3 -c "print(0.35 * $k, 0.085 * $k)")")
done
declare -A rate rss
for r in $(seq 1 "$ROUNDS"); do
  for spec in "${beds[@]}"; do
    set -- $spec
    n=$(($(wc -l < "$1") - 1))
    steps=$((PSTEPS / n))
    out=$( { /usr/bin/time -f "RSS %M" "$BIN" bench --bed "$1" --set domain.lx=$2 --set domain.ly=$3 \
      --threads 1 --integrators verlet --fluid on --steps $steps --reps 1 --warmup 50 ; } 2>&1 )
    rate[$n]+="$(awk '$1 == "verlet" { print $4 }' <<< "$out") "
    rss[$n]+="$(awk '$1 == "RSS" { print $2 }' <<< "$out") "
    echo "  round $r: N = $n, $steps steps: $(awk '$1 == "verlet" { print $4 }' <<< "$out") p-steps/s"
  done
done
for n in "${!rate[@]}"; do echo "$n ${rate[$n]}| ${rss[$n]}"; done | sort -n > $T/results.txt
python3 - $T/results.txt <<'PY'
import sys, statistics as s
rows = []
for line in open(sys.argv[1]):
    n, rest = line.split(" ", 1)
    a, b = rest.split("|")
    rows.append((int(n), [float(x) for x in a.split()], max(float(x) for x in b.split())))
base = s.median(rows[0][1])
print(f"{'N':>8} {'median p-steps/s':>17} {'vs 3000':>8} {'per-round ratio':>16} {'peak RSS MiB':>13} {'kB/grain':>9}")
for n, r, m in rows:
    per = "/".join(f"{x / y:.2f}" for x, y in zip(r, rows[0][1]))
    print(f"{n:>8} {s.median(r):>17.3e} {s.median(r) / base:>8.3f} {per:>16} {m / 1024:>13.1f} {m * 1.024 / n:>9.2f}")
(n0, _, m0), (n1, _, m1) = rows[0], rows[-1]
print(f"marginal memory per grain (N = {n0} to {n1}): {(m1 - m0) * 1024 / (n1 - n0):.0f} bytes")
PY
