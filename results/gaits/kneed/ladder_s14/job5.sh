#!/bin/bash
# session 14 job 5: failed rows whose latest ladder converged at the point with transcription error > 1e-2 (not refined),
# laddered again from a solved source 1 step away with --refine-below inf (job 4: 3 of 3 such scuffs refined into gaits)
cd /tmp/gaits-table/clone14c
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "job5 start $(date -u +%T) code $(git log -1 --format=%h)"
echo "job5 points (PYTHONPATH=. python ladder_s14/scuffs.py results/gaits/kneed): 4,0.9,-2.15;3,0.6,-2.15;3.5,0.6,-4.3;3,0.5,-2.15;6.5,1,-4.3;3,1,4.3;7,1,2.15;5,0.6,4.3;7,1,4.3;4.5,0.6,4.3;5.5,0.6,4.3;3.5,1,0;6,1,2.15;6.5,0.6,4.3;6.5,0.9,2.15;7,0.5,4.3;6,0.6,4.3"
/usr/bin/time -f "job5: %e s wall, %U+%S s CPU" python -m problems.gaits.table_ladder results/gaits/kneed --points "4,0.9,-2.15;3,0.6,-2.15;3.5,0.6,-4.3;3,0.5,-2.15;6.5,1,-4.3;3,1,4.3;7,1,2.15;5,0.6,4.3;7,1,4.3;4.5,0.6,4.3;5.5,0.6,4.3;3.5,1,0;6,1,2.15;6.5,0.6,4.3;6.5,0.9,2.15;7,0.5,4.3;6,0.6,4.3" --again --attempts 1 --max-distance 1 --refine-below inf --workers 2
echo "job5 rc=$? $(date -u +%T)"
/tmp/gaits-table/final14.sh /tmp/gaits-table/clone14c   # ran as final14c.sh: results/gaits/kneed/ladder_s14/final14.sh with its clone path clone14c
