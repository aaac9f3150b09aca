#!/usr/bin/env bash
# bash results/track/sole_shadow/job2.sh CLONE OUTDIR: the OpenSim walk AW seed 0 shadow-free and at the
# default (paths kept, for where_opensim), and the walk seed 0 with the plain sole term at this code (side by
# side with job 1's shadow-free walk); run from a clone.
set -eu
cd "$1"; out=$2; mkdir -p "$out"
. /work/main/.venv/bin/activate
export PYTHONPATH="$PWD"  # the clone's package, not the editable install's /work/main
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
/usr/bin/time -v python results/track/sole_shadow/ab.py "$out/ab2.jsonl" opensim_walk:sole_sd_px=2+sole_shadow_free=1 \
    opensim_walk walk:sole_sd_px=2 2> "$out/ab2.time"
