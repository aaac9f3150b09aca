#!/usr/bin/env bash
# track-video session 15, job 2 (track slot): the sole term alone (sole_sd_px=2) on seed 1 of the turning and OpenSim
# walks, and the OpenSim walk's default on seed 1 (its baseline); run from a clone given as $1, output $2.
# usage: bash results/track/video-s15/job2.sh CLONE OUT.jsonl
set -eu
cd "$1"
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
/usr/bin/time -v python results/track/video-turn/ab.py "$2" turning_walk:sole=2+seed=1 opensim_walk:seed=1 opensim_walk:sole=2+seed=1
