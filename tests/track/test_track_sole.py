"""problems.track.sole: the silhouette's bottom against the body's lowest foot row
(hand-computed quads and masks)."""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.sole import SOLE_NU, column_bottoms, quad_bottom, sole_log_likelihood


def test_quad_bottom_of_a_horizontal_and_a_tilted_quad() -> None:
    q = np.array([[[10.0, 100.0], [30.0, 100.0]],  # horizontal, half-width 3: rows 97..103, columns 10..30
                  [[0.0, 0.0], [30.0, 40.0]]])  # axis (0.6, 0.8) * 50, normal (-0.8, 0.6)
    w = np.array([[3.0, 3.0], [5.0, 5.0]])
    bottom, left, right = quad_bottom(q, w)
    assert bottom == pytest.approx([103.0, 43.0])  # 40 + 5 * 0.6
    assert left == pytest.approx([10.0, -4.0]) and right == pytest.approx([30.0, 34.0])  # 0 - 5 * 0.8, 30 + 4


def test_column_bottoms() -> None:
    mask = np.zeros((6, 4), bool)
    mask[1:4, 1] = True
    mask[5, 2] = True
    assert column_bottoms(mask).tolist() == [-1.0, 3.0, 5.0, -1.0]


def test_sole_term_is_the_student_t_of_the_row_difference() -> None:
    mask = np.zeros((200, 100), bool)
    mask[50:121, 40:61] = True  # the silhouette's bottom row is 120 over columns 40..60
    feet = [0]
    q = np.array([[[[42.0, 118.0], [58.0, 118.0]]], [[[42.0, 113.0], [58.0, 113.0]]],  # bottoms 120, 115
                  [[[80.0, 118.0], [95.0, 118.0]]]])  # columns 80..95: no foreground there
    w = np.full((3, 1, 2), 2.0)
    out = sole_log_likelihood(q, w, feet, mask, sd_px=2.0)
    r = (115.0 - 120.0) / 2.0
    assert out[0] == pytest.approx(0.0, abs=1e-12)
    assert out[1] == pytest.approx(-0.5 * (SOLE_NU + 1) * np.log1p(r * r / SOLE_NU), rel=1e-12)
    assert out[2] == 0.0  # no evidence
    assert out[1] < out[0]
    # a second person far below in the same columns is outside the searched band
    mask[190:200, 40:61] = True
    assert sole_log_likelihood(q, w, feet, mask, sd_px=2.0) == pytest.approx(out, abs=1e-12)


def test_shadow_mask_takes_a_darkened_background_and_not_dark_clothes() -> None:
    """A textured background darkened by 10 % (vtest.avi's soft shadows) is a shadow and leaves
    the silhouette with keep_shadows=False; a dark patch (ratio 0.25) and a patch of another
    hue at the background's brightness stay foreground."""
    from problems.track.background import BackgroundModel

    rng = np.random.default_rng(0)
    base = rng.integers(90, 170, (60, 80, 3)).astype(np.float64)
    frames = [np.clip(base + rng.normal(0, 2.0, base.shape), 0, 255).astype(np.uint8) for _ in range(5)]
    model = BackgroundModel.fit(frames)
    frame = np.clip(base + rng.normal(0, 2.0, base.shape), 0, 255)
    frame[10:30, 5:25] *= 0.9  # shadow
    frame[10:30, 30:50] *= 0.25  # dark clothes
    frame[10:30, 55:75] = base[10:30, 55:75][..., [2, 0, 1]]  # same brightness, other chromaticity
    frame = frame.astype(np.uint8)
    shadow, kept = model.shadow_mask(frame), model.foreground_mask(frame, keep_shadows=False)
    full = model.foreground_mask(frame)
    assert full[12:28, 7:23].mean() > 0.9  # the shadow is foreground to the plain mask
    assert shadow[12:28, 7:23].mean() > 0.9 and kept[12:28, 7:23].mean() < 0.05
    for cols in (slice(32, 48), slice(57, 73)):
        assert shadow[12:28, cols].mean() < 0.05 and kept[12:28, cols].mean() > 0.9
    assert not kept[40:, :].any()  # background stays background
