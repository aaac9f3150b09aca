#!/usr/bin/env bash
# bash results/track/sole_shadow/job4.sh CLONE OUTDIR: the AW walk seed 1 with the sole term (its drift from frame
# ~90, results/track/video-s15) and the OpenSim walk AW seed 0 at the default with 300 particles (3x the committed
# case's 100: is its short first step a search failure?), paths kept; run from a clone.
set -eu
cd "$1"; out=$2; mkdir -p "$out"
. /work/main/.venv/bin/activate
export PYTHONPATH="$PWD"  # the clone's package, not the editable install's /work/main
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
/usr/bin/time -v python results/track/sole_shadow/ab.py "$out/ab4.jsonl" walk:sole_sd_px=2+seed=1 \
    opensim_walk:particles=300 2> "$out/ab4.time"
