"""vtest with ImageLikelihood's follow_box default set to real_video.START_BOX (experiment): gate.py OUT [real_video options]."""
import sys
import problems.track.likelihood_image as L
from problems.track.real_video import START_BOX, main
d = list(L.ImageLikelihood.__init__.__defaults__)
d[-1] = START_BOX
L.ImageLikelihood.__init__.__defaults__ = tuple(d)
raise SystemExit(main(["--out", sys.argv[1], *sys.argv[2:]]))
