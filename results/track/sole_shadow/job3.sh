#!/usr/bin/env bash
# bash results/track/sole_shadow/job3.sh CLONE OUTDIR: vtest (300 frames, 150 particles) with a weaker sole term
# (sole_sd_px=6, about the vtest camera's largest calibration residual 6.87 px; gated), then the OpenSim walk AW
# seed 0 at the default and with sole_sd_px=2 (paths kept, for video-opensim/feet.py); run from a clone.
set -eu
cd "$1"; out=$2; mkdir -p "$out"
. /work/main/.venv/bin/activate
export PYTHONPATH="$PWD"  # the clone's package, not the editable install's /work/main
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
v=/work/shared/data/video/vtest.avi
/usr/bin/time -v python results/track/vtest_levers/vt.py "$out/vt_sole6_gate" sole_sd_px=6 sole_gate=1 --video $v --frames 300 2> "$out/vt_sole6_gate.time"
/usr/bin/time -v python results/track/sole_shadow/ab.py "$out/ab3.jsonl" opensim_walk opensim_walk:sole_sd_px=2 2> "$out/ab3.time"
