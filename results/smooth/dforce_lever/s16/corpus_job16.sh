#!/bin/bash
# smooth-eval session 16: sigma_dforce per case at 9c42ef8's smoother (clone /tmp/smooth-eval/c16, grf_lever.py of 8d1cdc4)
# usage: corpus04_job.sh D:CASE ...
cd /tmp/smooth-eval/c16 && export PYTHONPATH=. OMP_NUM_THREADS=1
O=/tmp/smooth-eval/out16; mkdir -p $O
echo "# code: git clone of $(git rev-parse --short HEAD) + grf_lever.py of 8d1cdc4, smooth slot, one thread, shared machine; $(date -u +%H:%M:%S) start"
for spec in "$@"; do
  d=${spec%%:*}; c=${spec#*:}
  echo "=== $c --dforce $d ($(date -u +%H:%M:%S))"
  save=; case $c in opensim_*) save="--save $O/dforce${d}_$c.npz";; esac   # grf_lever.py since 1f7430a: --save only with plates
  /usr/bin/time -f "wall %e s, user %U s, sys %S s, max RSS %M kB" /work/main/.venv/bin/python results/smooth/grf_lever/grf_lever.py --case $c --dforce $d \
     $save --row $O/dforce${d}_$c.json 2>&1
done
echo "# end $(date -u +%H:%M:%S)"
