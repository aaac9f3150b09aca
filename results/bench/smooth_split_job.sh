#!/bin/bash
# smooth-core session 15, job 1: bench.smooth_split in a clone of 05134c8 (smooth slot 15:55:58-16:07 UTC,
# 11:05.9 wall, 340.8+8.3 s CPU, load 5.4 -> 5.7); output results/bench/smooth_split.md
cd /tmp/smooth-core/clone && . /work/main/.venv/bin/activate
date -u; uptime
/usr/bin/time -v python -m bench.smooth_split --seconds 4 --rate 120 --solve-seconds 1 --solve-rate 120 --solve-iterations 5,150 --out /tmp/smooth-core/clone/results/bench/smooth_split.md
date -u; uptime
