#!/bin/bash
cd /tmp/gaits-table/src
exec /work/main/.venv/bin/python -m problems.gaits.table_touch /tmp/gaits-table/kw2 --workers 2
