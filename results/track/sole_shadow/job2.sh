#!/usr/bin/env bash
# bash results/track/sole_shadow/job2.sh CLONE OUTDIR: the AW walk seed 0 with the sole term shadow-free and
# plain, side by side (paths kept); run from a clone.
set -eu
cd "$1"; out=$2; mkdir -p "$out"
. /work/main/.venv/bin/activate
export PYTHONPATH="$PWD"  # the clone's package, not the editable install's /work/main
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
/usr/bin/time -v python results/track/sole_shadow/ab.py "$out/ab2.jsonl" walk:sole_sd_px=2+sole_shadow_free=1 \
    walk:sole_sd_px=2 2> "$out/ab2.time"
