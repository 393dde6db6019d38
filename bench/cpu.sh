#!/usr/bin/env bash
# User CPU time per 1000 steps of `bedload bench` for several labelled
# (environment, binary) configurations, alternating, medians of ROUNDS.
# Each value is (U(3S steps) - U(S steps)) / 2S, so setup cancels. On a
# shared machine the wall clock counts the time other processes hold the
# core; user CPU time does not (it still feels a busy SMT sibling).
# Usage: bench/cpu.sh ROUNDS S LABEL:ENV=VALUE:BINARY ... -- [bench options]
# Example (the kernel paths of one build, fluid on):
#   bench/cpu.sh 5 1000 scalar:BEDLOAD_KERNEL=scalar:target/release/bedload \
#     avx512:BEDLOAD_KERNEL=avx512:target/release/bedload -- --integrators verlet --fluid on
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=$1
S=$2
shift 2
cfgs=()
while [ "$1" != "--" ]; do
  cfgs+=("$1")
  shift
done
shift
declare -A res
tmp=$(mktemp -d)
utime() { # env binary steps args...
  local envv=$1 bin=$2 steps=$3
  shift 3
  env "$envv" /usr/bin/time -o "$tmp/t" -f "%U" "$bin" bench --threads 1 --reps 1 --steps "$steps" "$@" >/dev/null 2>&1
  cat "$tmp/t"
}
for _ in $(seq "$rounds"); do
  for c in "${cfgs[@]}"; do
    IFS=: read -r label envv bin <<<"$c"
    u1=$(utime "$envv" "$bin" "$S" "$@")
    u3=$(utime "$envv" "$bin" $((3 * S)) "$@")
    res[$label]="${res[$label]:-} $(python3 -c "print(f'{($u3 - $u1) / (2 * $S) * 1000:.3f}')")"
  done
done
rm -r "$tmp"
for c in "${cfgs[@]}"; do
  IFS=: read -r label _ _ <<<"$c"
  python3 -c "
import statistics
v = [float(x) for x in '${res[$label]}'.split()]
print(f'$label: median {statistics.median(v):.3f} s per 1000 steps ({\" \".join(f\"{x:.3f}\" for x in v)})')"
done
