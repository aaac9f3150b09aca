"""``python -m problems.track``: track one walking person in a video or a keypoint file (the command lives in :mod:`problems.track.cli`)."""

from problems.track.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
