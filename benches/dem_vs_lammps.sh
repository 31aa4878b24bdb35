#!/usr/bin/env bash
# Sphere gas side by side with LAMMPS (serial, gran/hooke, no friction) at the same N, eta,
# stiffness and time step. Usage: benches/dem_vs_lammps.sh [N] [STEPS]
# Prints particle-steps per second of both and their ratio. Needs /usr/bin/lmp.
set -euo pipefail
N=${1:-4096}; STEPS=${2:-20000}
cd "$(dirname "$0")/.."
cargo build --release -q
BIN=target/release/haff
TMP=$(mktemp -d)
# haff: time a fixed number of steps via --until-time (dt is written to run.json)
$BIN dem --n "$N" --beta 0 --alpha 0.9 --eta 0.007 --until-time 1e-9 --out "$TMP/probe" --quiet
DT=$(python3 -c "import json;print(json.load(open('$TMP/probe/run.json'))['dt [d sqrt(m/T0)]'])")
K=$(python3 -c "import json;print(json.load(open('$TMP/probe/run.json'))['stiffness_k [T0/d^2]'])")
B=$(python3 -c "import json;print(json.load(open('$TMP/probe/run.json'))['box_side [d]'])")
UNTIL=$(python3 -c "print($DT*$STEPS)")
S0=$(date +%s.%N)
$BIN dem --n "$N" --beta 0 --alpha 0.9 --eta 0.007 --until-time "$UNTIL" --no-rescale --out "$TMP/haff" --quiet
S1=$(date +%s.%N)
HAFF=$(python3 -c "print($N*$STEPS/($S1-$S0))")
# LAMMPS: lattice start (random overlap-free insertion is not in this version), same k and dt.
# gamma_n for alpha = 0.9 with reduced mass m/2: gamma = sqrt(4 k mu/((pi/ln(1/alpha))^2+1)),
# LAMMPS's gamma_n is per unit effective mass: gamma_n = gamma/mu.
GN=$(python3 -c "import math;k=$K;mu=0.5;q=math.pi/math.log(1/0.9);print(math.sqrt(4*k*mu/(q*q+1))/mu)")
M=$(python3 -c "import math;print(math.ceil($N**(1/3)))")
cat > "$TMP/in.lmp" <<IN
units lj
atom_style sphere
boundary p p p
comm_modify vel yes
region box block 0 $B 0 $B 0 $B
create_box 1 box
lattice sc $(python3 -c "print(($B/$M)**-3)")
create_atoms 1 box
set type 1 diameter 1.0 density $(python3 -c "import math;print(6/math.pi)")
velocity all create 0.3333333 12345 dist gaussian mom yes
pair_style gran/hooke $K NULL $GN 0.0 0.0 0
pair_coeff * *
neighbor 0.1 bin
neigh_modify delay 0 every 1 check yes
fix 1 all nve/sphere
timestep $DT
thermo 100000
run $STEPS
IN
S0=$(date +%s.%N); (cd "$TMP" && /usr/bin/lmp -in in.lmp -log log.lammps >/dev/null); S1=$(date +%s.%N)
NA=$(grep -m1 -E "Created [0-9]+ atoms" "$TMP/log.lammps" | awk "{print \$2}")
LMP=$(python3 -c "print($NA*$STEPS/($S1-$S0))")
echo "N=$N steps=$STEPS dt=$DT k=$K"
echo "haff cpu   : $HAFF particle-steps/s"
echo "lammps ser.: $LMP particle-steps/s ($NA atoms)"
python3 -c "print('ratio haff/lammps = %.2f' % ($HAFF/$LMP))"
