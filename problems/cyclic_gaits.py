"""``python -m problems.cyclic_gaits``: one cyclic gait of a planar walker (the command lives in :mod:`problems.gaits.cyclic`)."""

from problems.gaits.cyclic import main

if __name__ == "__main__":
    raise SystemExit(main())
