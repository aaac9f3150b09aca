"""Re-run real_video's steps 1, 3, 4 on an existing OUT/track.h5 (the tracking step replaced by a no-op)."""
import sys
import problems.track.cli as C
from problems.track.real_video import main
C.main = lambda argv: 1
raise SystemExit(main(["--out", sys.argv[1], *sys.argv[2:]]))
