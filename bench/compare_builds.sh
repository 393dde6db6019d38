#!/usr/bin/env bash
# Two builds of bedload side by side on the bench bed: instruction counts
# per particle-step (callgrind, noise-free) and wall-clock particle-steps/s
# (medians of alternating rounds in one run of this script).
# Usage: bench/compare_builds.sh OLD_BINARY NEW_BINARY [rounds]
# Example (a refactor against the commit before it):
#   git worktree add /tmp/old HEAD~1 && (cd /tmp/old && cargo build --release)
#   bench/compare_builds.sh /tmp/old/target/release/bedload target/release/bedload
set -euo pipefail
cd "$(dirname "$0")/.."
old=$1
new=$2
rounds=${3:-5}
S=${STEPS:-100}
n=$(($(wc -l < bench/bed-3000.csv) - 1))
count() { # binary integrator fluid steps
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$1" bench --threads 1 \
    --integrators "$2" --fluid "$3" --steps "$4" --warmup 10 --reps 1 2>&1 |
    sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
}
echo "instructions per particle-step (callgrind, N = $n, $S steps)"
for cfg in "verlet on" "verlet off" "rk4 on"; do
  set -- $cfg
  for b in "$old" "$new"; do
    a=$(count "$b" "$1" "$2" "$S")
    c=$(count "$b" "$1" "$2" $((2 * S)))
    python3 -c "print(f'  $1 fluid=$2  {($c - $a) / ($S * $n):8.1f}  $b')"
  done
done
echo "wall clock: particle-steps/s, 1 thread, verlet, fluid on, medians of $rounds alternating rounds"
rate() {
  "$1" bench --threads 1 --integrators verlet --fluid on --steps 2000 --reps 1 2>/dev/null |
    awk '$1 == "verlet" && $2 == "on" {print $4; exit}'
}
ro=(); rn=()
for ((r = 0; r < rounds; r++)); do
  ro+=("$(rate "$old")")
  rn+=("$(rate "$new")")
done
python3 - "${ro[*]}" "${rn[*]}" <<'PY'
import statistics, sys
o = [float(x) for x in sys.argv[1].split()]
n = [float(x) for x in sys.argv[2].split()]
mo, mn = statistics.median(o), statistics.median(n)
print(f"  old {mo:.3e}  new {mn:.3e}  new/old {mn / mo:.3f}  (rounds: old {o}, new {n})")
PY
