#!/bin/bash
# smooth-core session 14: the smoother's OpenBLAS limit (SmoothOptions.blas_threads, 49aef54) side by side
# with OpenBLAS's default threads on a short solve, then the whole 4 s command to 120 Hz with the limit.
# Run in the smooth slot from a clone of the commit: bash results/bench/smooth_blas14_job.sh
cd /tmp/smooth-core/clone14 && . /work/main/.venv/bin/activate
echo "code $(git rev-parse --short HEAD); start $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/time -f "%e s wall %U+%S s CPU" python -m bench.smooth_levers --seconds 0.5 --rate 60 --variants default,blas-none --out results/bench/smooth_levers_blas14.json
echo "exit $?; end $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/time -f "%e s wall %U+%S s CPU" python -m bench.smooth --parts whole --threads 1 --whole-timeout 780
echo "exit $?; end $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
