"""vtest with an ImageLikelihood default replaced (experiment): vt.py OUT KEY=VAL ... [--video PATH]
(group_weights as torso:3,head:2; arguments starting with -- go to real_video)."""
import sys
import problems.track.likelihood_image as L
from problems.track.real_video import main
out = sys.argv[1]
co = L.ImageLikelihood.__init__.__code__
names = co.co_varnames[1:co.co_argcount]
d = list(L.ImageLikelihood.__init__.__defaults__); first = len(names) - len(d)
opts = [a for a in sys.argv[2:] if not a.startswith('-') and '=' in a]
passed = [a for a in sys.argv[2:] if a not in opts]
for a in opts:
    k, v = a.split('=')
    d[names.index(k) - first] = ({x.split(':')[0]: float(x.split(':')[1]) for x in v.split(',')} if k == 'group_weights' else float(v))
L.ImageLikelihood.__init__.__defaults__ = tuple(d)
raise SystemExit(main(["--out", out, "--frames", "60", "--particles", "150", *passed]))
