#!/usr/bin/env bash
# bash results/track/sole_shadow/job1.sh CLONE OUTDIR: vtest (300 frames, 150 particles) with the sole term
# gated (sole_sd_px=2) and gated + shadow-free; run from a clone.
set -eu
cd "$1"; out=$2; mkdir -p "$out"
. /work/main/.venv/bin/activate
export PYTHONPATH="$PWD"  # the clone's package, not the editable install's /work/main
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
v=/work/shared/data/video/vtest.avi
/usr/bin/time -v python results/track/vtest_levers/vt.py "$out/vt_sole2_gate" sole_sd_px=2 sole_gate=1 --video $v --frames 300 2> "$out/vt_sole2_gate.time"
/usr/bin/time -v python results/track/vtest_levers/vt.py "$out/vt_sole2_shadowfree" sole_sd_px=2 sole_shadow_free=1 sole_gate=1 --video $v --frames 300 2> "$out/vt_sole2_shadowfree.time"
