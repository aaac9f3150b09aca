"""``python -m problems.batch`` on local clips: outputs, status table, resume, refusals,
the summary figure and bad input."""

from __future__ import annotations

import h5py
import pytest

from batch_helpers import keypoint_file, same_hdf5, status_rows, two_hips_clip, walk_clips
from problems.batch.cli import main
from problems.batch.table import FIELDS
from problems.contact.estimation import main as contact_main


@pytest.mark.slow
def test_batch_writes_one_output_per_clip_and_resumes(tmp_path, capsys):
    clips = walk_clips(tmp_path / "clips", 2)
    two_hips_clip(tmp_path / "clips" / "hips.h5")
    out = tmp_path / "out"
    argv = ["contact", str(tmp_path / "clips" / "*.h5"), "--out", str(out), "--workers", "1", "--", "--quiet"]
    assert main(argv) == 1                                  # one clip refused
    rows = status_rows(out)
    assert list(rows[0]) == list(FIELDS)
    by_clip = {r["clip"]: r for r in rows}
    assert len(rows) == 3 and set(by_clip) == {str(c) for c in clips} | {str(tmp_path / "clips" / "hips.h5")}
    hips = by_clip[str(tmp_path / "clips" / "hips.h5")]
    assert hips["status"] == "refused" and "contact needs at least 10" in hips["reason"] and hips["output"] == ""
    assert not (out / "hips.h5").exists()
    for clip in clips:
        row = by_clip[str(clip)]
        assert row["status"] == "solved" and row["reason"] == "" and row["output"] == f"{clip.stem}.h5"
        assert 50 < float(row["metric"]) <= 100            # % of the root force explained
        with h5py.File(out / row["output"]) as f:
            assert f.attrs["status"] == "solved"
            assert f.attrs["explained_fraction"] * 100 == pytest.approx(float(row["metric"]), rel=1e-12)
        assert "status        solved" in (out / "logs" / f"{clip.stem}.log").read_text()
    assert (out / "summary.pdf").stat().st_size > 0 and (out / "summary.png").stat().st_size > 0
    # the same clip through the task CLI directly (its main, in this process) gives the same file
    direct = tmp_path / "direct.h5"
    assert contact_main([str(clips[0]), "--out", str(direct), "--quiet"]) == 0
    assert same_hdf5(direct, out / "walk0.h5") == []
    # rerun: nothing recomputed, the refusal kept with its reason
    capsys.readouterr()
    before = {p.name: p.stat().st_mtime_ns for p in out.glob("*.h5")}
    assert main(argv) == 1
    assert "(3 already in" in capsys.readouterr().out
    assert status_rows(out) == rows
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("*.h5")} == before


def test_retry_failed_reruns_only_the_refused_clip(tmp_path):
    two_hips_clip(tmp_path / "hips.h5")
    out = tmp_path / "out"
    argv = ["contact", str(tmp_path / "*.h5"), "--out", str(out), "--workers", "1", "--no-progress"]
    assert main(argv) == 1
    assert main(argv + ["--retry-failed"]) == 1
    rows = status_rows(out)
    assert [r["status"] for r in rows] == ["refused", "refused"]


@pytest.mark.parametrize("case", ["no_match", "out_is_file", "workers_0", "other_task_table", "unknown_task"])
def test_bad_input_is_one_line_exit_2(tmp_path, case, capsys):
    two_hips_clip(tmp_path / "hips.h5")
    out = tmp_path / "out"
    pattern = str(tmp_path / "*.h5")
    argv = ["contact", pattern, "--out", str(out)]
    if case == "no_match":
        argv[1] = str(tmp_path / "*.nothing")
    elif case == "out_is_file":
        out.write_text("x")
    elif case == "workers_0":
        argv += ["--workers", "0"]
    elif case == "other_task_table":
        assert main(["smooth", pattern, "--out", str(out), "--workers", "1", "--no-progress"]) == 1
        capsys.readouterr()
    elif case == "unknown_task":
        argv[0] = "dance"
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    if case in ("no_match", "workers_0", "unknown_task"):
        assert not out.exists()


@pytest.mark.slow
def test_smooth_and_track_batches(tmp_path):
    """The other two tasks: smooth clips that cannot converge in 2 iterations are kept as
    'failed' with the stage's reason (``--polish none``: since b130baa the command polishes an
    uncertified last stage by default, which can certify such a tiny clip); keypoint files are
    tracked (a few frames)."""
    clips = walk_clips(tmp_path / "walks", 2, frames=8)
    out = tmp_path / "smooth"
    assert main(["smooth", str(tmp_path / "walks" / "*.h5"), "--out", str(out), "--workers", "2", "--no-progress",
                 "--", "--rate", "30", "--max-iterations", "2", "--polish", "none"]) == 1
    rows = status_rows(out)
    assert sorted(r["clip"] for r in rows) == sorted(map(str, clips))
    for r in rows:
        # one stage (8 frames at 30 Hz), solved twice at 2 iterations each: the continuation
        # pass with flatter contact gates, then at the defaults (SmoothOptions.continuation_zeta)
        assert r["status"] == "failed" and "Maximum_Iterations_Exceeded" in r["reason"] and float(r["metric"]) == 2 + 2
        with h5py.File(out / r["output"]) as f:
            assert f["smooth"].attrs["status"] == "failed"
    for name in ("a", "b"):
        keypoint_file(tmp_path / "kp" / f"{name}.h5")
    out = tmp_path / "track"
    assert main(["track", str(tmp_path / "kp" / "*.h5"), "--out", str(out), "--workers", "1", "--no-progress",
                 "--", "--particles", "10", "--frames", "3", "--quiet"]) == 0
    rows = status_rows(out)
    assert [r["status"] for r in rows] == ["solved", "solved"] and all(float(r["metric"]) > 0 for r in rows)


def test_unreachable_scheduler_is_one_line_exit_2(tmp_path, capsys):
    two_hips_clip(tmp_path / "hips.h5")
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exit_:
        main(["contact", str(tmp_path / "*.h5"), "--out", str(out), "--scheduler", "nonsense://x"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.startswith("error: --scheduler nonsense://x") and err.count("\n") == 1
    assert not out.exists()
