#!/usr/bin/env bash
# results/track/kp-depth/oracle_dims.py from a clone at 8e53caa (one thread), CLIPS as arguments
set -euo pipefail
C=/tmp/track-kp/s15/oclone
cd $C
export PYTHONPATH=$C OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "code $(git rev-parse HEAD) clips $*"; date -u +%T; uptime
/usr/bin/time -v /work/main/.venv/bin/python results/track/kp-depth/oracle_dims.py /tmp/track-kp/s15/oracle "$@"
date -u +%T; uptime
