#!/usr/bin/env bash
# bedload against LAMMPS on one core, side by side (docs/performance.md).
#
#   bench/lammps/compare.sh            # from the repository root or anywhere
#
# Installs Debian's `lammps` if `lmp` is missing, builds bedload, and runs
# both codes from the same settled bed (bench/bed-3000.csv) with the same
# contact law (Hertz with E_eff = E / (2 (1 - nu^2)), Tsuji damping with the
# same alpha, Mindlin tangential k_t = 8 G_eff a with eta_t / eta_n =
# sqrt(k_t / k_n), Coulomb mu, no attraction), rigid bottom wall, gravity,
# periodic x and y, dt and neighbour skin, no fluid, velocity Verlet, one
# thread, for WARMUP + STEPS steps. The two are alternated ROUNDS times; the
# medians of the timed STEPS and their ratio are printed. Then the final
# states of the last round are compared (contacts, overlaps, kinetic energy,
# mean height, particle positions) against stated tolerances: the check
# fails (exit 1) when the two did not do the same physics. Tolerances:
# contacts 1%, mean overlap 2%, max overlap 5%, mean height of the mobile
# grains 1e-4, kinetic energy 30%, and at least 99% of the mobile grains
# within 1e-3 d of each other. The kinetic energy of a settled bed is carried
# by a few small "rattlers" bouncing in the pores under the fixed layer,
# whose paths are chaotic (any rounding difference grows), so it agrees
# less well than the bulk; docs/performance.md shows the numbers.
#
# Environment: STEPS (2000), WARMUP (200), ROUNDS (5), BED (bench/bed-3000.csv),
# OUT (target/lammps-compare), BIN (a bedload binary; default: this tree's
# release build), OTHER (a second bedload binary, e.g. an older build, run in
# every round before BIN: its rate, its ratio to LAMMPS and the median of the
# rounds' BIN / OTHER ratios are printed too; the agreement check is BIN's).
set -euo pipefail
cd "$(dirname "$0")/../.."
STEPS=${STEPS:-2000}
WARMUP=${WARMUP:-200}
ROUNDS=${ROUNDS:-5}
BED=${BED:-bench/bed-3000.csv}
OUT=${OUT:-target/lammps-compare}
mkdir -p "$OUT"

if ! command -v lmp > /dev/null; then
  echo "installing Debian's lammps (needs root or sudo)..." >&2
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
  $SUDO apt-get install -y lammps > "$OUT/apt.log" 2>&1 || {
    $SUDO apt-get update > /dev/null 2>&1 && $SUDO apt-get install -y lammps > "$OUT/apt.log" 2>&1
  } || { echo "could not install lammps; see $OUT/apt.log" >&2; exit 2; }
fi
if [ -z "${BIN:-}" ]; then cargo build --release --quiet; BIN=target/release/bedload; fi

# Parameters from bedload's paper-3 config (the bench's base), so both codes
# use the numbers the simulator uses.
"$BIN" config paper-3 > "$OUT/config.toml"
read -r E NU ALPHA MU RHO LX LY DT SKIN_D50 D50 G <<< "$(python3 - "$OUT/config.toml" <<'PY'
import sys, tomllib
c = tomllib.load(open(sys.argv[1], "rb"))
p, d, t = c["particles"], c["domain"], c["time"]
g = d["gravity"]
assert g[0] == 0 and g[1] == 0, "the LAMMPS input assumes vertical gravity"
print(p["youngs_modulus"], p["poisson_ratio"], c["contact"]["damping_alpha"], p["friction"],
      p["density"], d["lx"], d["ly"], t["dt"], c["neighbor"]["skin_d50"], p["size"]["d50"], -g[2])
PY
)"
# LAMMPS takes a restitution e and computes Tsuji's alpha(e) polynomial:
# invert it for bedload's alpha. Pair: k_t coefficient 8 G_eff, eta_t / eta_n
# = sqrt(8 G_eff / (4/3 E_eff)). Wall: LAMMPS 2022's fix wall/gran uses
# E / (2 (1 - nu)) (measured: a grain resting on the wall), so pass the E that
# gives bedload's rigid wall E_eff = E / (1 - nu^2).
read -r REST KT XGT EW KTW SKIN <<< "$(python3 - "$E" "$NU" "$ALPHA" "$SKIN_D50" "$D50" <<'PY'
import sys, math
E, nu, a, skin, d50 = map(float, sys.argv[1:6])
P = lambda e: 1.2728-4.2783*e+11.087*e**2-22.348*e**3+27.467*e**4-18.022*e**5+4.8218*e**6
lo, hi = 0.0, 1.0
for _ in range(200):
    m = 0.5 * (lo + hi)
    lo, hi = (m, hi) if P(m) > a else (lo, m)
G = E / (2 * (1 + nu))
e_eff, g_eff = E / (2 * (1 - nu * nu)), G / (2 * (2 - nu))
e_w, g_w = E / (1 - nu * nu), G / (2 - nu)
print(repr(m), repr(8 * g_eff), repr(math.sqrt(8 * g_eff / (4 / 3 * e_eff))),
      repr(e_w * 2 * (1 - nu)), repr(8 * g_w), repr(skin * d50))
PY
)"
"$BIN" export lammps-data "$BED" --density "$RHO" --lx "$LX" --ly "$LY" --zhi 0.3 --out "$OUT/bed.data" > /dev/null
N=$(($(wc -l < "$BED") - 1))

run_bedload() { # [binary]
  "${1:-$BIN}" bench --bed "$BED" --threads 1 --integrators verlet --fluid off \
    --steps "$STEPS" --reps 1 --warmup "$WARMUP" --final-state "$OUT/bedload-final.csv" 2> /dev/null \
    | awk '$1 == "verlet" { print $4 }'
}
run_lammps() {
  OMP_NUM_THREADS=1 lmp -in bench/lammps/in.bench -log "$OUT/lammps.log" -screen none \
    -var data "$OUT/bed.data" -var final "$OUT/lammps-final.dump" \
    -var E "$E" -var nu "$NU" -var e "$REST" -var alpha "$ALPHA" -var kt "$KT" -var xgt "$XGT" \
    -var mu "$MU" -var Ew "$EW" -var ktw "$KTW" -var skin "$SKIN" -var g "$G" -var dt "$DT" \
    -var warmup "$WARMUP" -var steps "$STEPS"
  # the second "Loop time" is the timed run
  awk -v n="$N" -v s="$STEPS" '/^Loop time of/ { t = $4 } END { printf "%.6e\n", n * s / t }' "$OUT/lammps.log"
}

echo "bed $BED: $N grains; dt = $DT s; skin = $SKIN m; $WARMUP + $STEPS steps; $ROUNDS rounds alternating; one core each"
echo "LAMMPS: $(lmp -h | sed -n "s/^Large-scale Atomic.*Simulator - //p" | head -1) (Debian $(dpkg-query -W -f "\${Version}" lammps 2>/dev/null || echo "?"))"
b=(); l=(); o=()
for r in $(seq 1 "$ROUNDS"); do
  if [ -n "${OTHER:-}" ]; then
    o+=("$(run_bedload "$OTHER")")
  fi
  b+=("$(run_bedload)")
  l+=("$(run_lammps)")
  echo "  round $r: bedload ${b[-1]} p-steps/s, LAMMPS ${l[-1]} p-steps/s${OTHER:+, $OTHER ${o[-1]} p-steps/s}"
done
python3 - "${b[*]}" "${l[*]}" "${o[*]}" "${OTHER:-}" <<'PY'
import sys, statistics as s
b = [float(x) for x in sys.argv[1].split()]
l = [float(x) for x in sys.argv[2].split()]
mb, ml = s.median(b), s.median(l)
if sys.argv[3]:
    o = [float(x) for x in sys.argv[3].split()]
    mo = s.median(o)
    r = s.median([x / y for x, y in zip(b, o)])
    print(f"median particle-steps/s of {sys.argv[4]}: {mo:.3e}, ratio to LAMMPS {mo / ml:.2f}; "
          f"bedload / it, median of the rounds' ratios: {r:.3f}")
print(f"median particle-steps/s: bedload {mb:.3e}, LAMMPS {ml:.3e}; ratio bedload / LAMMPS = {mb / ml:.2f}")
PY
echo "physical agreement after $WARMUP + $STEPS steps (last round):"
python3 bench/lammps/compare.py "$BED" "$OUT/bedload-final.csv" "$OUT/lammps-final.dump" "$LX" "$LY" "$RHO" \
  '{"contacts": 0.01, "mean_overlap_d": 0.02, "max_overlap_d": 0.05, "kinetic_energy": 0.3, "mean_z_mobile": 1e-4, "fraction_within_1e-3_d": 0.99}'
