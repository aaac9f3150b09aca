#!/bin/bash
# smooth-core session 14: the whole 4 s command to 120 Hz without the last-stage polish (--polish none), with the
# smoother's OpenBLAS limit (49aef54): how much of the command's time the Gauss-Newton stages take alone.
# Run in the smooth slot from a clone of the commit: bash results/bench/smooth_nopolish14_job.sh
cd /tmp/smooth-core/clone14 && . /work/main/.venv/bin/activate
T=$(mktemp -d)
python -c "import sys; from bench.smooth import clip; from problems.mocap.motion_file import write_motion; write_motion(sys.argv[1], clip('deepmimic_run', 4.0))" $T/clip.h5
echo "code $(git rev-parse --short HEAD); start $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/time -f "%e s wall %U+%S s CPU" timeout 780 python -m problems.smooth $T/clip.h5 --out $T/out.h5 --rate 120 --threads 1 --polish none
echo "exit $?; end $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
rm -rf $T
