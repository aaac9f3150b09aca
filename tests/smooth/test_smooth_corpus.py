"""The corruption corpus: reproducible by seed, with the stated statistics, valid files."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from problems.mocap.motion_file import read_motion
from problems.smooth import corpus
from problems.smooth.corpus import (CLEAN_CLIPS, DATA_DIR, DROP_FRAME_FRACTION, OUTLIER_FRACTION, OUTLIER_M,
                                    build_clip, build_corpus, correlated_noise, statistics,
                                    write_clip)


@pytest.fixture(scope="module")
def walk():
    return read_motion(DATA_DIR / "deepmimic_walk.h5")


def _digest(clip) -> str:
    return hashlib.sha256(np.ascontiguousarray(clip.motion.positions).tobytes()).hexdigest()


def test_same_seed_same_values_different_seed_differs(walk):
    a = build_clip(walk, "deepmimic_walk", "global", 0)
    b = build_clip(walk, "deepmimic_walk", "global", 0)
    c = build_clip(walk, "deepmimic_walk", "global", 1)
    assert _digest(a) == _digest(b)
    assert _digest(a) != _digest(c)
    assert not np.array_equal(a.missing, c.missing)


def test_same_seed_same_file_bytes_of_positions(tmp_path, walk):
    clip = build_clip(walk, "deepmimic_walk", "relative", 3)
    write_clip(tmp_path / "a.h5", clip)
    write_clip(tmp_path / "b.h5", build_clip(walk, "deepmimic_walk", "relative", 3))
    a, b = read_motion(tmp_path / "a.h5"), read_motion(tmp_path / "b.h5")
    assert a.positions.tobytes() == b.positions.tobytes()
    assert a.root_relative is True


def test_noise_process_has_unit_std_and_the_stated_correlation():
    rng = np.random.default_rng(5)
    fps = 60.0
    x = correlated_noise(rng, 4000, (50,), fps)          # 2e5 samples
    assert abs(x.std() - 1.0) < 0.01                       # MC error of the std ~ 1/sqrt(2 * n_eff)
    lag = 2                                                # 2 frames = 1/30 s
    r = np.mean(x[lag:] * x[:-lag])
    expected = np.exp(-(lag / fps) ** 2 / (4 * corpus.NOISE_TIME_S ** 2))
    assert abs(r - expected) < 0.02


def test_every_clip_has_the_stated_statistics():
    clips = build_corpus(0)
    assert [c.name for c in clips] == [f"{n}-{v}" for n in CLEAN_CLIPS for v in ("global", "relative")]
    for clip in clips:
        m = clip.motion
        T, J = m.positions.shape[:2]
        s = statistics(clip)
        assert len(clip.dropped_frames) == round(DROP_FRAME_FRACTION * T)
        assert np.all(np.isnan(m.positions[clip.dropped_frames]))
        np.testing.assert_array_equal(np.isnan(m.positions[..., 0]), clip.missing)
        side, start, length = clip.foot_gap
        foot = [m.names.index(f"{side}_{p}") for p in ("ankle", "heel", "toe", "mtp")]
        assert np.all(clip.missing[start:start + length][:, foot])
        assert length == round(0.25 * T)
        n_present = (~clip.missing).sum()
        exact = 1 if clip.root_relative else 0
        eligible = n_present - exact * (~clip.missing[:, m.names.index("pelvis")]).sum()
        assert clip.outliers.sum() == round(OUTLIER_FRACTION * eligible)
        # noise: realised RMS against the drawn sigmas. Smallest clip: 73 x 17 x 3 samples with
        # a correlation length ~5 frames at 60 Hz, n_eff ~ 750, so the relative standard error
        # of an RMS is ~1/sqrt(2 n_eff) = 2.6 %; 0.1 is ~4 standard errors.
        assert abs(s["noise_rms_m"] / s["noise_sigma_rms_m"] - 1.0) < 0.1
        noisy = clip.noise_sigma[clip.noise_sigma > 0]
        assert len(noisy) == J - exact and np.all((noisy >= 0.02) & (noisy <= 0.05))
        clean = np.asarray(m.reference_positions)
        if clip.root_relative:
            clean = clean - clean[:, m.names.index("pelvis"):m.names.index("pelvis") + 1]
            pel = m.positions[~clip.missing[:, m.names.index("pelvis")], m.names.index("pelvis")]
            assert np.all(pel == 0.0)
        jumps = np.linalg.norm(m.positions - clean, axis=2)[clip.outliers]
        assert np.all(jumps > OUTLIER_M - 5 * 0.05 * np.sqrt(3))   # the 20 cm jump plus noise
        assert m.reference_ground is not None


def test_written_file_is_a_valid_motion_file_with_references(tmp_path):
    clean = read_motion(DATA_DIR / "opensim_gait2354_walk.h5")
    clip = build_clip(clean, "opensim_gait2354_walk", "global", 0)
    write_clip(tmp_path / "c.h5", clip)
    back = read_motion(tmp_path / "c.h5")
    np.testing.assert_array_equal(back.reference_positions, clean.positions)
    np.testing.assert_array_equal(back.reference_grf["left"]["force"], clean.reference_grf["left"]["force"])
    assert back.reference_ground[1] == clean.reference_ground[1]
    assert back.reference_attrs["belt_speed_mps"] == clean.reference_attrs["belt_speed_mps"]
    assert back.subject.mass_kg == clean.subject.mass_kg
    assert back.root_relative is False


def test_cli_writes_the_corpus_and_rejects_bad_input(tmp_path, capsys):
    assert corpus.main(["--out", str(tmp_path / "c")]) == 0
    files = sorted(p.name for p in (tmp_path / "c").iterdir())
    assert "corpus.json" in files and len(files) == 2 * len(CLEAN_CLIPS) + 1
    (tmp_path / "f").write_text("x")
    with pytest.raises(SystemExit) as e:
        corpus.main(["--out", str(tmp_path / "f")])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")


def test_corpus_clips_are_the_first_two_seconds(data_dir):
    from problems.smooth.corpus import CLIP_SECONDS, trim
    walk = read_motion(data_dir / "deepmimic_walk.h5")
    cut = trim(walk)
    assert CLIP_SECONDS == 2.0 and cut.n_frames == 61 and walk.n_frames > 61
    assert np.array_equal(cut.positions, walk.positions[:61], equal_nan=True)
    osim = read_motion(data_dir / "opensim_gait2354_walk.h5")
    assert trim(osim) is osim                                          # 1.2 s: whole
    with pytest.raises(ValueError, match="force plates"):
        trim(osim, 0.5)
