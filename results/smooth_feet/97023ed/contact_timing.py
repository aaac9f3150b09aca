"""Contact timing of the smoother's result against the clean clip, per corpus case, from the
per-frame arrays the corpus evaluation committed (RUN/arrays/<case>-accel_where.npz; no solve):
per foot the clean clip's contact frames (metrics.clean_contact, the float metric's frames) and
the result's LOADED frames (vertical GRF > 20 N, the plates' stance threshold), as 0/1 strings at
the clip rate, the clean contact frames the result leaves unloaded, the result's loaded frames
in the clean clip's flight (no clean contact on that foot), and the pelvis height range along
the plane normal (clean: true normal; result: its own, mm; on a pelvis-relative track the
result's is its own placement, the clean clip's the truth).
usage: python results/smooth_feet/97023ed/contact_timing.py RUN_DIR [CASE ...]
"""
import sys
from pathlib import Path

import numpy as np

LOADED_N = 20.0


def case_lines(path: Path) -> list[str]:
    z = np.load(path)
    names = list(z["names"])
    pelvis = names.index("pelvis")
    out = [f"{path.name.replace('-accel_where.npz', '')} ({len(z['clean'])} frames at {float(z['fps']):g} Hz)"]
    for side in ("left", "right"):
        clean = z[f"clean_contact_{side}"].astype(bool)
        loaded = np.nan_to_num(z[f"grf_{side}"]) > LOADED_N
        out.append(f"  {side:5s} clean  {''.join('1' if c else '0' for c in clean)}")
        out.append(f"  {side:5s} result {''.join('1' if c else '0' for c in loaded)}")
        out.append(f"  {side:5s} clean contact frames {clean.sum()}, result unloaded in {(clean & ~loaded).sum()} of them; "
                   f"result loaded in clean flight {(loaded & ~clean).sum()} frames")
    for label, key, normal in (("clean", "clean", z["true_normal"]), ("result", "result", z["ground_normal"])):
        h = 1000 * (z[key][:, pelvis] @ normal)
        out.append(f"  pelvis height {label:6s} {np.nanmin(h):6.0f} .. {np.nanmax(h):6.0f} mm (range {np.nanmax(h) - np.nanmin(h):.0f})")
    return out


def main(argv: list[str]) -> None:
    run = Path(argv[0])
    cases = argv[1:] or sorted(p.name.replace("-accel_where.npz", "") for p in (run / "arrays").glob("*-accel_where.npz"))
    for case in cases:
        print("\n".join(case_lines(run / "arrays" / f"{case}-accel_where.npz")), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
