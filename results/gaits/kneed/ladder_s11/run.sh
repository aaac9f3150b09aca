#!/bin/bash
cd /tmp/gaits-table/src
exec /work/main/.venv/bin/python -m problems.gaits.table_ladder /tmp/gaits-table/kw --workers 2
