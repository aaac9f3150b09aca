"""Splitting the corpus evaluation into jobs (``problems.smooth.cases`` and the evaluation's
--only / --part / --reverse / --budget): every case once, claims between two jobs on one
output directory, and a partial run's table lists the missing cases as 'not run'."""

from __future__ import annotations

import csv
import os
import socket
import subprocess
import sys
import time
import types

import pytest

from problems.smooth import evaluation
from problems.smooth.cases import claim, claim_owner, parse_part, take_part
from problems.smooth.tables import not_run_rows, tex_table

CASES = [f"c{i}" for i in range(8)]


def test_parts_cover_every_case_once():
    parts = [take_part(CASES, k, 3) for k in (1, 2, 3)]
    assert parts[0] == ["c0", "c3", "c6"] and parts[2] == ["c2", "c5"]
    assert sorted(sum(parts, [])) == CASES
    assert parse_part("2/5") == (2, 5)
    for bad in ("0/2", "3/2", "1", "a/b", "1/0"):
        with pytest.raises(ValueError):
            parse_part(bad)


def test_a_live_claim_excludes_a_second_claimer_and_a_stale_one_is_taken_over(tmp_path):
    with claim(tmp_path, "c0") as first:
        assert first and claim_owner(tmp_path / "c0.claim") == f"{socket.gethostname()}:{os.getpid()}"
        with claim(tmp_path, "c0") as second:
            assert not second
    assert not (tmp_path / "c0.claim").exists()                 # released on exit
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / "c1.claim").write_text(f"{socket.gethostname()}:{dead.pid}\n")
    assert claim_owner(tmp_path / "c1.claim") is None
    with claim(tmp_path, "c1") as mine:
        assert mine
    with pytest.raises(RuntimeError), claim(tmp_path, "c2") as mine:
        raise RuntimeError("a crash releases the claim")
    assert not (tmp_path / "c2.claim").exists()


def test_not_run_rows_list_every_missing_case_without_numbers():
    rows = [{"clip": "b", "method": "smoother", "status": "solved", "mpjpe_mm": 1.0},
            {"clip": "b", "method": "butterworth", "status": "solved", "mpjpe_mm": 2.0}]
    table = not_run_rows(rows, ["a", "b"], ["smoother", "butterworth"])
    assert [(r["clip"], r["method"], r["status"]) for r in table] == [
        ("a", "smoother", "not run"), ("a", "butterworth", "not run"),
        ("b", "smoother", "solved"), ("b", "butterworth", "solved")]
    assert all("mpjpe_mm" not in r for r in table[:2])
    assert r"\multicolumn{14}{l}{not run}" in tex_table(table, "cmd")


@pytest.fixture
def fake_smoother(monkeypatch):
    """The evaluation with a stand-in smoother (the clean clip, 0.3 s each on the
    evaluation's clock) and no clean-clip kinematic fit, recording the cases it computes.
    The evaluation's clock is a stand-in that only the stand-in smoother advances, so the
    ``--budget`` checks do not depend on the machine's load (at load 9 the real clock spent
    a 60 s budget on the first case's corpus build and metrics)."""
    from test_smooth_evaluation import _stand_in

    calls: list[str] = []
    clock = [0.0]

    def load(rate=None, threads=None):
        def run(motion):
            calls.append(motion.source)
            clock[0] += 0.3
            return _stand_in(motion, rate or 120.0)
        return run

    monkeypatch.setattr(evaluation, "time", types.SimpleNamespace(perf_counter=lambda: clock[0],
                                                                  process_time=time.process_time))
    monkeypatch.setattr(evaluation, "load_smoother", load)
    monkeypatch.setattr(evaluation, "reference_rows",
                        lambda clip: [{"clip": clip.name, "method": m, "status": ""} for m in evaluation.REFERENCE_ROWS])
    return calls


ARGS = ["--methods", "smoother", "--no-plots", "--video", "", "--rate", "30"]
TWO = "opensim_gait2354_walk-global,opensim_gait2354_walk-relative"


def test_only_part_budget_and_not_run_rows(tmp_path, fake_smoother, capsys):
    out = tmp_path / "r"
    assert evaluation.main(["--out", str(out), "--only", TWO, "--part", "2/2"] + ARGS) == 0
    assert sorted(p.name for p in (out / "clips").iterdir()) == ["opensim_gait2354_walk-relative.json"]
    rows = {(r["clip"], r["method"]): r["status"] for r in csv.DictReader((out / "metrics.csv").open())}
    assert rows[("opensim_gait2354_walk-relative", "smoother")] == "solved"
    assert rows[("opensim_gait2354_walk-global", "smoother")] == "not run"
    assert rows[("deepmimic_run-global", "butterworth")] == "not run"
    assert len(rows) == 8 * len(evaluation.METHODS) + 3                   # + input, clean, start of the case run
    capsys.readouterr()
    assert evaluation.main(["--out", str(out), "--only", TWO, "--budget", "60"] + ARGS) == 0
    err = capsys.readouterr().err
    assert "walk-relative.json, skipped" in err and len(fake_smoother) == 2     # the second was done
    assert evaluation.main(["--out", str(out), "--only", "deepmimic_jump-global,deepmimic_jump-relative",
                            "--budget", "0.1"] + ARGS) == 0
    assert "not started: deepmimic_jump-relative" in capsys.readouterr().err
    assert len(fake_smoother) == 3
    with pytest.raises(SystemExit) as e:
        evaluation.main(["--out", str(out), "--only", "nosuch-global"] + ARGS)
    assert e.value.code == 2
    with pytest.raises(SystemExit):
        evaluation.main(["--out", str(out), "--part", "3/2"] + ARGS)


def test_a_case_claimed_by_a_live_job_is_skipped(tmp_path, fake_smoother, capsys):
    out = tmp_path / "r"
    (out / "clips").mkdir(parents=True)
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / "clips" / "opensim_gait2354_walk-global.claim").write_text(f"{socket.gethostname()}:{other.pid}\n")
        assert evaluation.main(["--out", str(out), "--only", TWO, "--reverse"] + ARGS) == 0
    finally:
        other.kill()
        other.wait()
    assert "claimed by" in capsys.readouterr().err
    assert sorted(p.name for p in (out / "clips").iterdir()) == ["opensim_gait2354_walk-global.claim",
                                                                 "opensim_gait2354_walk-relative.json"]
