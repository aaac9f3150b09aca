#!/bin/bash
# session 14 job 3: the 2 failed rows job 2's solved points made 1 step from an untried source, then the report/tests (final14.sh)
cd /tmp/gaits-table/clone14b
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "job3 start $(date -u +%T) code $(git log -1 --format=%h)"
/usr/bin/time -f "job3: %e s wall, %U+%S s CPU" python -m problems.gaits.table_ladder results/gaits/kneed --points "4,0.7,4.3;6,0.6,4.3" --max-distance 1 --attempts 4 --workers 2
echo "job3 rc=$? $(date -u +%T)"
/tmp/gaits-table/final14.sh
