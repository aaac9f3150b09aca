"""bench.gaits_command's text report (results/bench/gaits_main_command.txt): every run's wall
and CPU seconds, exit code and status line, the medians, the commit and the load; bad input
is exit 2 with nothing written. No command is run (fabricated timings)."""
from __future__ import annotations

from bench.gaits_command import main, text_report


def test_text_report_has_every_run_and_the_medians():
    result = dict(command="python -m problems.cyclic_gaits --slope 4.3", runs=3, wall_s=[6.0, 7.5, 6.5],
                  cpu_s=[4.0, 4.5, 4.25], median_s=6.5, exit_codes=[0, 0, 1],
                  status_lines=["status solved", "status solved", "status failed - x"],
                  candidates=[["knee sequence free: solved"], [], []], loadavg=(3.5, 3.0, 2.5))
    text = text_report(result, "abc1234", [])
    lines = text.splitlines()
    assert lines[0].startswith("command: python -m problems.cyclic_gaits --slope 4.3")
    assert "commit: abc1234 (no uncommitted change" in text and "load average after the runs 3.50 / 3.00 / 2.50" in text
    assert [line.split()[:4] for line in lines[5:8]] == [["1", "6.00", "4.00", "0"], ["2", "7.50", "4.50", "0"],
                                                         ["3", "6.50", "4.25", "1"]]
    assert "median wall: 6.50 s; median CPU: 4.25 s" in text
    assert "run 1 knee sequence free: solved" in text
    assert "uncommitted changes in the code: problems/x.py" in text_report(result, "abc1234", ["problems/x.py"])


def test_bad_runs_is_exit_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "t.txt"
    assert main(["--runs", "0", "--out", str(out)]) == 2
    assert not out.exists() and "--runs must be at least 1" in capsys.readouterr().err
