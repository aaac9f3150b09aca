#!/usr/bin/env bash
# track-video session 15, job 3 (track slot): the sole term (sole_sd_px=2) with the kinematic prior on the three
# video clips, seed 0 (their defaults: results/track/video-86d180e); run from a clone given as $1, output $2.
# usage: bash results/track/video-s15/job3.sh CLONE OUT.jsonl
set -eu
cd "$1"
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
/usr/bin/time -v python results/track/video-turn/ab.py "$2" walk:prior=kinematic+sole=2 opensim_walk:prior=kinematic+sole=2 turning_walk:prior=kinematic+sole=2
