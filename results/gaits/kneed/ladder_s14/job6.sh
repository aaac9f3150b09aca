#!/bin/bash
# session 14 job 6 (the lead, after the helpers stopped): the 3 rows scuffs.py still listed (job 5 was stopped before them); no slot (machine idle); clone of 4263954; then final14.sh /tmp/lead-table (job6_final.log)
cd /tmp/lead-table
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "job6 start $(date -u +%T) code $(git log -1 --format=%h)"
echo "job6 points (PYTHONPATH=. python results/gaits/kneed/ladder_s14/scuffs.py results/gaits/kneed): 3,1,4.3;7,1,2.15;7,1,4.3"
/usr/bin/time -f "job6: %e s wall, %U+%S s CPU" python -m problems.gaits.table_ladder results/gaits/kneed --points "3,1,4.3;7,1,2.15;7,1,4.3" --again --attempts 1 --max-distance 1 --refine-below inf --workers 2
echo "job6 rc=$? $(date -u +%T)"
