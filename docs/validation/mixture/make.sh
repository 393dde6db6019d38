#!/bin/sh
# The hiding tables of docs/validation.md, "Grain mixtures", from the runs
# made by (each niced, one core; commands in examples/sweeps/mixture-hiding.toml):
#   RUNS/sweep/{mix,coarse,fine}   bedload sweep examples/sweeps/mixture-hiding.toml --out RUNS/sweep
#   RUNS/coarse-d5, RUNS/fine-d5   the classes alone in the mix's flow (nominal d50 = 5.325 mm)
#   sh docs/validation/mixture/make.sh RUNS
set -eu
RUNS=${1:?usage: make.sh RUNS_DIR}
B=${BEDLOAD:-target/release/bedload}
HERE=$(dirname "$0")
python3 "$HERE/make.py" --bin "$B" --tag own-d50 \
    --mix "$RUNS/sweep/mix" --coarse "$RUNS/sweep/coarse" --fine "$RUNS/sweep/fine"
python3 "$HERE/make.py" --bin "$B" --tag same-flow --window 1.5 \
    --mix "$RUNS/sweep/mix" --coarse "$RUNS/coarse-d5" --fine "$RUNS/fine-d5"
