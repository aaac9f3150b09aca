#!/bin/bash
cd /tmp/smooth-core/clone && . /work/main/.venv/bin/activate
echo "start $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/time -f "%e s wall %U+%S s CPU" python -m bench.smooth_levers --seconds 0.5 --rate 120 --variants default --out results/bench/smooth_levers_blas_default.json
echo "exit $?; end $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
OPENBLAS_NUM_THREADS=1 /usr/bin/time -f "%e s wall %U+%S s CPU" python -m bench.smooth_levers --seconds 0.5 --rate 120 --variants default --out results/bench/smooth_levers_blas1.json
echo "exit $?; end $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
