#!/usr/bin/env bash
# track-kp session 16, job 4 (track slot): the oracle heading together with the one-sided ground term (2 cm) and
# the sole term on the turning walk seeds 0 and 1: does the ground term pin the depth once the heading is right?
# Run from a clone given as $1 (its own package first on the path), output $2.
# usage: bash results/track/kp-turn/job4.sh CLONE OUT_DIR
set -eu
cd "$1"
. /work/main/.venv/bin/activate
export PYTHONPATH="$1" OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
python -c "import problems, sys; assert problems.__file__.startswith('$1'), problems.__file__"
echo "code $(git rev-parse HEAD)"; date -u +%T; uptime
/usr/bin/time -v python results/track/kp-turn/ab.py "$2" turning_walk:oracle=1+ground=0.02+sole=2 turning_walk:oracle=1+ground=0.02+sole=2+seed=1
date -u +%T; uptime
