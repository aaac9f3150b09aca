#!/bin/bash
# session 14 job 4: gaits-nlp's chain points with exact gaits on the table's meshes (python -m bench.gaits_reach_table),
# laddered from the chains' sources with --refine-below inf (the passing scuff refines away), then report/tests
cd /tmp/gaits-table/clone14c
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "job4 start $(date -u +%T) code $(git log -1 --format=%h)"
/usr/bin/time -f "job4: %e s wall, %U+%S s CPU" python -m problems.gaits.table_ladder results/gaits/kneed --points "3.5,0.5,-4.3;4,0.7,4.3;4,0.8,4.3" --sources "4,0.5,-4.3;3.5,0.7,4.3;3.5,0.8,4.3" --again --attempts 1 --max-distance 1 --refine-below inf --workers 2
echo "job4 rc=$? $(date -u +%T)"
/tmp/gaits-table/final14.sh /tmp/gaits-table/clone14c   # ran as final14c.sh: results/gaits/kneed/ladder_s14/final14.sh with its clone path clone14c
