#!/bin/bash
# smooth-core session 15: the whole 4 s command to 120 Hz with the contact split (--contact-split, a measured
# option) and without the last-stage polish (--polish none), as results/bench/smooth_nopolish14_job.sh ran the
# default at 89bf8df (before 822e4d7's gravity tie changed the energy of world-frame tracks such as this one).
# Run in the smooth slot from a clone of the commit: bash results/bench/smooth_split_whole_job.sh CLONE
cd "$1" && . /work/main/.venv/bin/activate
T=$(mktemp -d)
python -c "import sys; from bench.smooth import clip; from problems.mocap.motion_file import write_motion; write_motion(sys.argv[1], clip('deepmimic_run', 4.0))" $T/clip.h5
echo "code $(git rev-parse --short HEAD); start $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/time -f "%e s wall %U+%S s CPU" timeout 780 python -m problems.smooth $T/clip.h5 --out $T/out.h5 --rate 120 --threads 1 --polish none --contact-split
echo "exit $?; end $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
rm -rf $T
