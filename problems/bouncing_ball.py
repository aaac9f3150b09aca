"""``python -m problems.bouncing_ball``: the bouncing ball of thesis 5.2 (the command lives in :mod:`problems.contact.ball_study`)."""

from problems.contact.ball_study import main

if __name__ == "__main__":
    raise SystemExit(main())
