"""estimate_lengths on noisy joints: the noise-bias correction of distances, and the lengths
of the smoothing corpus's corrupted clips against those of the clean clips.

Measured with problems.smooth.corpus's corruptions (seed 0, 2-5 cm correlated noise per
coordinate, 1 % outliers of 20 cm, gaps) applied to the WHOLE clean clips (the corpus itself
keeps their first 2 s, where the medians have fewer frames: segments mean 9.1 mm there),
corrupted minus clean over the 8 corpus clips, before this
correction (plain medians, rest frames chosen on the raw tracks) and after:
segments (thigh, shank, arms, trunk, widths) mean |error| 9.0 -> 6.9 mm, max 73 -> 59 mm
(the 10 cm pelvis-lumbar distance of the OpenSim walk); foot keys (foot, ankle, heel, toe
and mtp heights) mean 32.3 -> 25.6 mm, max 122 -> 80 mm. The foot heights stay the weak part: a median over the frames where the foot rests
of depths with 5-7 cm of noise each; since those medians no longer set a floor under the
ankle height on a noisy foot (``lengths.RIGID_FOOT_MAX_SPREAD``) the foot keys' mean is 21.8
mm (max 80), the segments unchanged.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from problems.mocap.lengths import _unbiased_distance, estimate_lengths
from problems.mocap.motion_file import read_motion
from problems.smooth.corpus import CLEAN_CLIPS, DATA_DIR, build_clip

FOOT_KEYS = ("foot", "ankle_height", "heel_height", "toe_height", "mtp_height")


def test_a_rigid_distance_keeps_its_median_and_a_noisy_one_loses_its_bias():
    d = np.full(50, 0.4)
    assert _unbiased_distance(d) == 0.4                                     # no spread: nothing removed
    rng = np.random.default_rng(0)
    for L, before, after in ((0.1, 0.023, 0.006), (0.2, 0.012, 0.001), (0.4, 0.006, 0.0002)):
        v = np.array([L, 0.0, 0.0]) + 0.05 * rng.standard_normal((200000, 3))       # 5 cm noise
        d = np.linalg.norm(v, axis=1)
        assert np.median(d) - L == pytest.approx(before, abs=0.001)               # the bias the noise adds
        assert abs(_unbiased_distance(d) - L) < after + 0.0005
    assert _unbiased_distance(np.array([np.nan])) is None
    assert math.isclose(_unbiased_distance(np.array([0.3, np.nan, 0.3])), 0.3)


@pytest.mark.slow
def test_corrupted_corpus_clips_give_nearly_the_clean_lengths():
    errors = {"foot": [], "segments": []}
    for name in CLEAN_CLIPS:
        clean = read_motion(DATA_DIR / f"{name}.h5")
        truth = estimate_lengths(clean)
        for variant in ("global", "relative"):
            noisy = estimate_lengths(build_clip(clean, name, variant, 0, seconds=None).motion)
            for key in truth.keys() & noisy.keys():
                errors["foot" if key in FOOT_KEYS else "segments"].append(1000 * abs(noisy[key] - truth[key]))
    seg, foot = np.array(errors["segments"]), np.array(errors["foot"])
    print(f"\nsegments mean {seg.mean():.1f} max {seg.max():.0f} mm; foot keys mean {foot.mean():.1f} "
          f"max {foot.max():.0f} mm")
    # the measured 6.9 / 59 and 21.8 / 80 mm (module docstring), below the uncorrected 9.0 / 73 and 32.3 / 122
    assert seg.mean() < 7.5 and seg.max() < 65.0
    assert foot.mean() < 24.0 and foot.max() < 90.0


def test_a_noisy_foot_does_not_raise_the_ankle_height():
    """First second of the corpus clip deepmimic_walk-global (seed 0): the foot's heel-toe distance
    spreads 36 mm (clean: 0 to rounding), so its rest depths (heel 127 mm against 51 clean)
    no longer set a floor under the ankle height: measured 46.3 mm against the clean 51.4
    (127.4 before)."""
    from dataclasses import replace

    from problems.mocap.lengths import RIGID_FOOT_MAX_SPREAD, _foot_spread
    from problems.smooth.foot_compare import cut
    clean = read_motion(DATA_DIR / "deepmimic_walk.h5")
    motion = cut(build_clip(clean, "deepmimic_walk", "global", 0).motion, 1.0)
    reference = replace(motion, positions=np.asarray(motion.reference_positions), confidence=None)
    assert _foot_spread(motion) > RIGID_FOOT_MAX_SPREAD and _foot_spread(clean) < 1e-9
    truth = estimate_lengths(reference)["ankle_height"]
    assert abs(estimate_lengths(motion)["ankle_height"] - truth) < 0.010
