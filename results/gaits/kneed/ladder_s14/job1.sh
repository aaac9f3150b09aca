#!/bin/bash
# session 14 job 1: the 6 never-laddered failed rows + the +4.3 rows next to session 13's new solved points
cd /tmp/gaits-table/clone14
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "job1 start $(date -u +%T) code $(git log -1 --format=%h)"
/usr/bin/time -f "job1: %e s wall, %U+%S s CPU" python -m problems.gaits.table_ladder results/gaits/kneed --points "3,0.9,-4.3;3.5,1,-4.3;3,1,-4.3;3,1,-2.15;7,0.9,4.3;7,1,4.3;4,0.8,4.3;4.5,0.9,4.3;4.5,1,4.3;5,0.6,4.3;5,0.8,4.3;5,0.9,4.3;5.5,0.7,4.3;5.5,0.9,4.3;6,0.7,4.3;6,0.8,4.3;6,1,4.3;6.5,0.6,4.3;6.5,0.8,4.3;7,0.6,4.3;7,0.8,4.3" --attempts 2 --workers 2
echo "job1 rc=$? end $(date -u +%T)"
