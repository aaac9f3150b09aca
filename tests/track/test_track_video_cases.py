"""The video-case driver: its report of finished and missing cases, and bad input."""

from __future__ import annotations

import json

import pytest

from problems.track.video_cases import main, report


def test_report_lists_finished_cases_with_the_targets_and_the_missing_ones(tmp_path):
    (tmp_path / "cases").mkdir()
    case = {"particles": 100, "frames": 191, "abs_mm": 110.0, "rel_mm": 71.0, "status": "ok", "ess_median": 80.0,
            "seconds": 99.0}
    (tmp_path / "cases" / "walk_video_kinematic.json").write_text(json.dumps(case))
    summary = report(tmp_path, [("walk", "kinematic"), ("turning_walk", "kinematic")], "cmd", "abc")
    assert summary["not_run"] == ["turning_walk/kinematic"]
    assert summary["cases"][0]["pass"] is False  # rel 71 > 70 mm
    table = (tmp_path / "table.md").read_text()
    assert "| walk | kinematic | 100 | 191 | 110 | 71 |" in table and "| turning_walk | kinematic | | | not run" in table
    assert (tmp_path / "metrics.csv").read_text().splitlines()[1].startswith("walk,kinematic,100,191,110,71,ok")


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    for argv in (["--out", str(tmp_path / "a"), "--particles", "5"], ["--out", str(tmp_path / "b"), "--budget", "0"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
