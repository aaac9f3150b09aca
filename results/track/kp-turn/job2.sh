#!/usr/bin/env bash
# track-kp session 16, job 2 (track slot): the one-sided ground term (above_ground.AboveGround, 2 cm) with the sole
# term (sole_sd_px=2) on the turning walk seeds 0 and 1 and the walk seed 0; run from a clone given as $1
# (its own package first on the path), output directory $2.
# usage: bash results/track/kp-turn/job2.sh CLONE OUT_DIR
set -eu
cd "$1"
. /work/main/.venv/bin/activate
export PYTHONPATH="$1" OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
python -c "import problems, sys; assert problems.__file__.startswith('$1'), problems.__file__"
/usr/bin/time -v python results/track/kp-turn/ab.py "$2" turning_walk:sole=2+ground=0.02 turning_walk:sole=2+ground=0.02+seed=1 walk:sole=2+ground=0.02
