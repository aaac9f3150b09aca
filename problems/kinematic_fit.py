"""``python -m problems.kinematic_fit``: fit the 12-part body to motion files (the command lives in :mod:`problems.mocap.kinematic_fit`)."""

from problems.mocap.kinematic_fit import main

if __name__ == "__main__":
    raise SystemExit(main())
