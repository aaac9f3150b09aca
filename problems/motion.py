"""``python -m problems.motion``: check and summarise motion files (the command lives in :mod:`problems.mocap.motion_file`)."""

from problems.mocap.motion_file import main

if __name__ == "__main__":
    raise SystemExit(main())
