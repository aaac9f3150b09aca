"""``python -m problems.batch``: one task over many clips (the command lives in :mod:`problems.batch.cli`)."""

from problems.batch.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
