#!/usr/bin/env bash
# Instruction count per particle-step of the stepper (valgrind/callgrind), a
# noise-free regression guard: the same binary and inputs give the same count
# whatever else the machine is doing. Usage: bench/callgrind.sh [integrator] [fluid]
# Prints instructions per particle-step = (Ir(2S steps) - Ir(S steps)) / (S * N).
set -euo pipefail
cd "$(dirname "$0")/.."
integ=${1:-verlet}
fluid=${2:-on}
S=${STEPS:-100}
cargo build --release --quiet
bin=target/release/bedload
count() {
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" bench --threads 1 \
    --integrators "$integ" --fluid "$fluid" --steps "$1" --reps 1 2>&1 | sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
}
a=$(count "$S")
b=$(count $((2 * S)))
n=$(($(wc -l < bench/bed-3000.csv) - 1))
python3 -c "print(f'$integ fluid=$fluid: {($b - $a) / ($S * $n):.1f} instructions per particle-step (N = $n, {($b-$a)/$S:.3e} per step)')"
