#!/bin/bash
# smooth-core session 14: length scaling (2, 4, 8 s of the walk at 120 Hz) and the 120 Hz stage profile
# (4 s of the run) with the smoother's OpenBLAS limit (49aef54; bench.smooth runs these parts under it, 89bf8df).
# Run in the smooth slot from a clone of the commit: bash results/bench/smooth_scaling14_job.sh
cd /tmp/smooth-core/clone14 && . /work/main/.venv/bin/activate
echo "code $(git rev-parse --short HEAD); start $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/time -f "%e s wall %U+%S s CPU" python -m bench.smooth --parts scaling profile --threads 1
echo "exit $?; end $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
