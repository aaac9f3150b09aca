"""Whether a corpus run's world-frame results are rolled as a whole, or only their plane (no solve).

``python results/smooth/tilt_probe/roll.py results/smooth/<run>``: per world-frame case, the
result's ground normal's tilt along the walking direction and sideways (deg; sideways =
up x forward, the clean pelvis's start-to-end direction), and for the noisy input (joints
within 10 cm of the clean clip), the start (3 Hz fit) and the result the rotation that best
maps the clean clip's joints onto theirs (scipy ``align_vectors`` about the centroids, all
frames): where it takes ``up``, forward and sideways (deg). A plane tilted under a body that is
not rolled is the plane's (and gravity's) own error.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation


def main(run: Path) -> int:
    """Print the lines (module docstring)."""
    print(f"# python results/smooth/tilt_probe/roll.py {run}")
    for f in sorted((run / "arrays").glob("*-global-accel_where.npz")):
        d = np.load(f)
        up = np.asarray(d["up"], float)
        pelvis = np.asarray(d["clean"])[:, 0]
        fwd = pelvis[-1] - pelvis[0]
        fwd = fwd - (fwd @ up) * up
        fwd /= np.linalg.norm(fwd)
        side = np.cross(up, fwd)
        n, g = np.asarray(d["ground_normal"]), np.asarray(d["gravity"])
        parts = [f"{f.name.replace('-accel_where.npz', '')}: result normal forward {np.degrees(n @ fwd):+.2f} sideways "
                 f"{np.degrees(n @ side):+.2f} deg, -gravity forward {np.degrees(-g @ fwd):+.2f} sideways {np.degrees(-g @ side):+.2f}"]
        clean = np.asarray(d["clean"]).reshape(-1, 3)
        for key in ("observed", "start", "result"):
            x = np.asarray(d[key]).reshape(-1, 3)
            ok = np.isfinite(x).all(axis=1) & np.isfinite(clean).all(axis=1)
            ok &= np.linalg.norm(np.where(ok[:, None], x - clean, 0.0), axis=1) < 0.1 if key == "observed" else ok
            rot, _ = Rotation.align_vectors(x[ok] - x[ok].mean(0), clean[ok] - clean[ok].mean(0))
            z = rot.apply(up)
            parts.append(f"{key} rolled forward {np.degrees(z @ fwd):+.2f} sideways {np.degrees(z @ side):+.2f}")
        print("; ".join(parts))
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1])))
