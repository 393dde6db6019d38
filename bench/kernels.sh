#!/usr/bin/env bash
# The pair-kernel paths side by side on the bench bed (1 thread, Verlet):
# particle-steps/s, medians of alternating rounds in one run of this script,
# and the ratio to the scalar kernel. Every path gives the same bits
# (tests/engine.rs, every_kernel_path_gives_the_same_bits).
# Usage: bench/kernels.sh [rounds] [fluid on|off]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-5}
fluid=${2:-on}
cargo build --release --quiet
bin=target/release/bedload
paths="scalar portable avx2 avx512"
for ((r = 0; r < rounds; r++)); do
  for k in $paths; do
    rate=$(BEDLOAD_KERNEL=$k "$bin" bench --threads 1 --integrators verlet --fluid "$fluid" \
      --steps 2000 --reps 1 2>/dev/null | awk '$1 == "verlet" {print $4; exit}')
    echo "$k $rate"
  done
done | python3 -c "
import sys, statistics
d = {}
for line in sys.stdin:
    k, v = line.split()
    d.setdefault(k, []).append(float(v))
base = statistics.median(d['scalar'])
print(f'pair kernels, verlet, fluid $fluid, 1 thread, medians of $rounds alternating rounds')
for k, v in d.items():
    m = statistics.median(v)
    print(f'  {k:9s} {m:.3e} particle-steps/s  x{m / base:.3f} of scalar  (rounds {[f\"{x:.2e}\" for x in v]})')
"
