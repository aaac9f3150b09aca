"""``python -m problems.contact``: ground plane, contact law, forces and torques from a motion file (the command lives in :mod:`problems.contact.estimation`)."""

from problems.contact.estimation import main

if __name__ == "__main__":
    raise SystemExit(main())
