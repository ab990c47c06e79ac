#!/usr/bin/env bash
# Regenerates every CLI figure the README shows (docs/figures/), with the commands it quotes.
set -euo pipefail
cd "$(dirname "$0")/.."
L=${LAGESH:-.venv/bin/lagesh}
out=docs/figures
mkdir -p "$out"
$L map --model 1dof --x e=-0.1:0.4:501 --y V=1:200:400 --set Fz=10000 --png "$out/map_1dof_eV.png"
$L map --model 2dof --x Fz=0:50000:501 --y V=1:200:400 --set e=0.1325 --png "$out/map_2dof_FzV.png"
$L study --model 1dof --rows k_psi=100000,75000,50000,25000 --set Fz=10000 --png "$out/study_kpsi.png"
$L bifurcation --model 1dof --sweep V=60:180:25 --set e=0.1325 --set Fz=10000 --png "$out/bifurcation_1dof.png"
$L simulate --model 1dof --nonlinear --set e=0.1325 --set V=100 --t-end 1 --png "$out/limit_cycle_run.png"
$L lqr --model 1dof --set e=0.1325 --set V=120 --png "$out/lqr_1dof.png"
$L compare --model 1dof --set e=0.1325 --set V=120 --png "$out/compare_1dof.png"
$L map --model 1dof --x Fz=0:50000:201 --y V=1:200:200 --set e=0.1325 --set V=120 --controller lqr --png "$out/envelope_lqr.png"
