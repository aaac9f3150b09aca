#!/usr/bin/env bash
# track-video session 15, job 1 (track slot): the sole term alone (ImageLikelihood(sole_sd_px=2)) on the whole
# walk and OpenSim walk video cases, seed 0, and the walk on seed 1; run from a clone given as $1, output $2.
# usage: bash results/track/video-s15/job1.sh CLONE OUT.jsonl
set -eu
cd "$1"
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
/usr/bin/time -v python results/track/video-turn/ab.py "$2" walk:sole=2 opensim_walk:sole=2 walk:sole=2+seed=1
