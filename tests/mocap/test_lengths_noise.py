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
of depths with 5-7 cm of noise each; with the ankle height of a noisy foot
(``lengths.RIGID_FOOT_MAX_SPREAD``) by stature the foot keys' mean was 21.8 mm (max 80); with
its rest frames chosen without the height band and its ankle height from the deepest rest
depth (session 11) 10.6 mm (max 54), the segments unchanged.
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
    # the measured 6.9 / 59 and 10.6 / 54 mm (module docstring), below the uncorrected 9.0 / 73 and 32.3 / 122
    assert seg.mean() < 7.5 and seg.max() < 65.0
    assert foot.mean() < 12.0 and foot.max() < 60.0


def test_a_noisy_foot_takes_its_ankle_height_from_its_rest_depths():
    """The smoothing corpus's 8 clips as the evaluation smooths them (seed 0, first 2 s): every
    foot is noisy (heel-toe spread > 1 cm; clean: 0 to rounding), so its ankle height is the
    larger of Drillis & Contini's and the deepest rest depth (rest frames chosen without the
    height band). Ankle height noisy - clean measured RMS 10.5 mm, max |.| 19.0 mm (the
    stature rule it replaces: 19.3 / 39.0; seeds 0-2, 24 cases: 12.5 / 27.8 against 21.6 /
    60.5). Shorter clips are noisier: first 1 s, RMS 19.5 against the stature's 21.7 (the
    walk's 1 s cut +18.3 mm, -5.1 by stature, +76 with the banded rest depths as a floor)."""
    from dataclasses import replace

    from problems.mocap.lengths import RIGID_FOOT_MAX_SPREAD, _foot_spread
    errors = []
    for name in CLEAN_CLIPS:
        clean = read_motion(DATA_DIR / f"{name}.h5")
        assert _foot_spread(clean) < 1e-9
        for variant in ("global", "relative"):
            motion = build_clip(clean, name, variant, 0).motion
            reference = replace(motion, positions=np.asarray(motion.reference_positions), confidence=None)
            assert _foot_spread(motion) > RIGID_FOOT_MAX_SPREAD
            errors.append(estimate_lengths(motion)["ankle_height"] - estimate_lengths(reference)["ankle_height"])
    errors = 1000 * np.array(errors)
    assert np.sqrt(np.mean(errors ** 2)) < 11.0 and np.abs(errors).max() < 20.0
