"""``python -m problems.gait_table``: a gait table over speeds, step lengths and slopes (the command lives in :mod:`problems.gaits.table`)."""

from problems.gaits.table import main

if __name__ == "__main__":
    raise SystemExit(main())
