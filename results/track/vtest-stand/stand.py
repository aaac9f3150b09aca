"""python results/track/vtest-stand/stand.py OUT RATE_STOP RATE_GO [real_video options]:
``python -m problems.track.real_video`` (the command at its defaults: gated by its start box)
with the walkers' standing mode (``problems/track/standing.py``, a measured option) installed on
every walker prior the CLI builds: per particle stop / walk-on rates RATE_STOP / RATE_GO (1/s).
Nothing else changes."""
import sys

import problems.track.cli as cli
from problems.track.real_video import main
from problems.track.standing import with_standing

rate_stop, rate_go = float(sys.argv[2]), float(sys.argv[3])
make_prior = cli.make_prior


def patched(name, *args, **kwargs):
    prior, extra = make_prior(name, *args, **kwargs)
    return (with_standing(prior, rate_stop, rate_go) if name != "kinematic" else prior), extra


cli.make_prior = patched
raise SystemExit(main(["--out", sys.argv[1], *sys.argv[4:]]))
