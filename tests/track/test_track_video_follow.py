"""The person's blob followed without the tracker (problems.track.video_follow): it stays on
the person through a passer-by and a missing frame, and the MAP pelvis's offset from it."""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.camera import look_at
from problems.track.video_follow import WindowFollower, follow_blob, follow_table


def _masks():
    """A 20 x 40 px person moving 5 px right per frame from u = 100, a larger passer-by
    crossing from the right 60 px away, and frame 3 empty."""
    out = []
    for k in range(6):
        m = np.zeros((200, 400), bool)
        if k != 3:
            u = 100 + 5 * k
            m[80:120, u - 10:u + 10] = True  # centroid (u - 0.5, 99.5)
        v = 300 - 20 * k
        m[60:140, v - 20:v + 20] = True  # the passer-by, 4x larger, never nearer than 60 px
        out.append(m)
    return out


def test_follow_blob_stays_on_the_person():
    blob = follow_blob(_masks(), (80, 60, 130, 140))
    expected = np.array([[100 + 5 * k - 0.5, 99.5, 800] for k in range(6)])
    expected[3] = np.nan
    np.testing.assert_allclose(blob, expected, atol=1e-9)
    with pytest.raises(ValueError, match="start box"):
        follow_blob(_masks(), (0, 0, 50, 50))


def test_follow_table_offsets_and_speed():
    cam = look_at([0.0, -10.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], 500.0, (400, 200))
    T, fps = 5, 10.0
    pelvis = np.stack([np.array([0.12 * k, 0.0, 1.0]) for k in range(T)])  # 1.2 m/s along world x
    positions = np.stack([pelvis, pelvis + [0, 0, 0.5]], axis=1)
    uv = cam.project(pelvis)
    blob = np.column_stack([uv + [3.0, -4.0], np.full(T, 500.0)])
    t = follow_table(cam, positions, ["pelvis", "neck"], fps, blob, ess=np.full(T, 7.0), fallen=np.zeros(T))
    np.testing.assert_allclose(np.hypot(t["offset_u_px"], t["offset_v_px"]), 5.0, atol=1e-9)
    np.testing.assert_allclose(t["ground_speed_m_s"], 1.2, atol=1e-9)
    np.testing.assert_allclose(t["travel_deg"], 0.0, atol=1e-9)
    assert t["ess"][0] == 7.0 and t["fallen_fraction"][0] == 0.0 and t["blob_area_px"][0] == 500.0


def test_window_follower_stays_on_a_person_who_stops_beside_another():
    """He walks 5 px per frame, stops at u = 115; a larger person walks up to him (their blobs
    merge, 2.9x his area) and stands touching him. The blob follower's centroid goes to the
    merged blob's; the window (the start box's size, mean shift) stays on him."""
    masks = []
    for k in range(8):
        m = np.zeros((200, 400), bool)
        u = 100 + 5 * min(k, 3)  # stops at frame 3
        m[80:120, u - 10:u + 10] = True  # him: 20 x 40 px, centroid (u - 0.5, 99.5)
        x = max(220 - 20 * k, u + 10)  # the other's left edge: touches him from frame 5
        m[80:120, x:x + 60] = True  # a group: 60 x 40 px
        masks.append(m)
    box = (80, 70, 120, 130)  # 40 x 60 px around him on frame 0: his size + 10 px a side
    window = WindowFollower(box)
    centres = []
    for m in masks:
        pixels, count = window.step(m)
        assert pixels.shape == m.shape and count == pixels.sum()
        centres.append(window.last.copy())
    assert np.allclose(centres[0], [99.5, 99.5])
    assert all(np.hypot(*(c - [114.5, 99.5])) < 11 for c in centres[3:]), centres
    merged = follow_blob(masks, box)
    assert merged[-1, 2] == 800 + 2400 and merged[-1, 0] - 114.5 > 25  # the blob follower: the pair's centroid
