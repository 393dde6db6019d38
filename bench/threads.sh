#!/usr/bin/env bash
# Two threads against two single-thread processes (docs/performance.md,
# issue 11's target "two threads give at least what two independent
# single-thread processes give together"). Alternates ROUNDS times:
#   A: one `bedload bench --threads 2` alone;
#   B: two `bedload bench --threads 1` started together;
# and prints the medians of the aggregate particle-steps/s (wall clock: the
# machine's two vCPUs are what is being shared) and their ratio, with one
# single-thread process alone as the reference.
#   bench/threads.sh        (env: ROUNDS=5, STEPS=3000, FLUID=on, INTEG=verlet, BIN)
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${ROUNDS:-5}
STEPS=${STEPS:-3000}
FLUID=${FLUID:-on}
INTEG=${INTEG:-verlet}
if [ -z "${BIN:-}" ]; then cargo build --release --quiet; BIN=target/release/bedload; fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
rate() { # threads, output file
  "$BIN" bench --threads "$1" --integrators "$INTEG" --fluid "$FLUID" --steps "$STEPS" --reps 1 --warmup 100 2>/dev/null |
    awk -v i="$INTEG" '$1 == i { print $4 }' > "$2"
}
one="" two="" pair=""
for r in $(seq "$ROUNDS"); do
  rate 1 "$tmp/one"
  rate 2 "$tmp/two"
  rate 1 "$tmp/p1" & rate 1 "$tmp/p2" & wait
  o=$(cat "$tmp/one") t=$(cat "$tmp/two")
  p=$(python3 -c "print($(cat "$tmp/p1") + $(cat "$tmp/p2"))")
  echo "  round $r: 1 thread $o, 2 threads $t, two 1-thread processes $p particle-steps/s"
  one+="$o " two+="$t " pair+="$p "
done
python3 - "$one" "$two" "$pair" <<'PY'
import sys, statistics as s
one, two, pair = ([float(x) for x in a.split()] for a in sys.argv[1:])
m1, m2, mp = s.median(one), s.median(two), s.median(pair)
print(f"1 thread: {m1:.3e}  2 threads: {m2:.3e} ({m2 / m1:.2f}x)  "
      f"two 1-thread processes: {mp:.3e} ({mp / m1:.2f}x)")
print(f"2 threads / two processes: {m2 / mp:.3f} (per round: "
      + " ".join(f"{a / b:.2f}" for a, b in zip(two, pair)) + ")")
PY
