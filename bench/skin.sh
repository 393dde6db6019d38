#!/usr/bin/env bash
# Neighbour-list skin in a flowing run (docs/performance.md): paper-3 from the
# settled bench bed, velocity Verlet, 0.05 s spin-up + 0.15 s of flow, one
# thread, for each skin (in d50); prints wall time, rebuilds and stage shares.
#   bench/skin.sh [skins...]      (default: 0.1 0.2 0.3 0.5)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
skins=("$@"); [ ${#skins[@]} -gt 0 ] || skins=(0.1 0.2 0.3 0.5)
mkdir -p target/skin
for s in "${skins[@]}"; do
  d=target/skin/skin-$s
  target/release/bedload run paper-3 --out "$d" --force --threads 1 --quiet \
    --set particles.bed='"bench/bed-3000.csv"' --set time.integrator='"verlet"' \
    --set time.spinup=0.05 --set time.duration=0.15 --set neighbor.skin_d50=$s > "$d.txt" 2>&1 || { cat "$d.txt"; exit 1; }
  echo "skin $s d50: $(grep -E '^steps|^time per stage' "$d.txt" | tr -s ' ' | tr '\n' ' ')"
done
