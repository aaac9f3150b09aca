#!/bin/bash
# smooth-eval session 16: sigma_dforce 0.4 (both OpenSim cases), 0.45 and 0.35 (relative) at 9c42ef8 (clone /tmp/smooth-eval/c16)
cd /tmp/smooth-eval/c16 && export PYTHONPATH=. OMP_NUM_THREADS=1
O=/tmp/smooth-eval/out16; mkdir -p $O
echo "# code: git clone of $(git rev-parse --short HEAD), smooth slot, one thread, shared machine; $(date -u +%H:%M:%S) start"
for spec in 0.4:relative 0.4:global 0.45:relative 0.35:relative; do
  d=${spec%%:*}; c=${spec##*:}
  echo "=== opensim_gait2354_walk-$c --dforce $d ($(date -u +%H:%M:%S))"
  /usr/bin/time -f "wall %e s, user %U s, sys %S s, max RSS %M kB" /work/main/.venv/bin/python results/smooth/grf_lever/grf_lever.py --case opensim_gait2354_walk-$c --dforce $d \
     --save $O/dforce${d}_$c.npz --row $O/dforce${d}_$c.json 2>&1
done
echo "# end $(date -u +%H:%M:%S)"
