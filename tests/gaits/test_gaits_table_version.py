"""Issue 16 items 3 and 7: the table's point policy (a failed warm start is never retried
cold, converted starts included) and the code version recorded per row (the gait code's
git commit + the policy), which makes a resume at another code version refuse."""

from __future__ import annotations

import math
import subprocess
from types import SimpleNamespace

import numpy as np
import pytest

from problems.gaits import table, table_points
from problems.gaits.judge import Gait
from problems.gaits.table_points import POINT_POLICY, TableConfig, pack_payload, search_point
from problems.gaits.table_version import gait_code_version

KW = TableConfig("kneed", "radau5", 54, "thesis", 300, 120.0)
POINT = {"speed_kmh": 4.0, "step_length_m": 0.8, "slope_deg": -4.3}
NEIGHBOUR = {"speed_kmh": 4.0, "step_length_m": 0.8, "slope_deg": -2.15}


def _failed(request, solution) -> Gait:
    return Gait(request=request, status="failed", reason="stand-in", solution=solution, problem=None, controls={},
                x0=np.zeros(0), period=math.nan, speed=math.nan, step_length=math.nan, resim_error=math.inf,
                transcription_error=math.inf, resim_speed=math.nan, resim_step_length=math.nan,
                floquet=np.zeros(0), resim=None)


@pytest.fixture
def calls(monkeypatch):
    """Stand-ins for the NLP: every search fails; records (sequence, start given, cold_fallback)."""
    seen = []

    def search(request, warm, warm_request, options, cold_fallback=True, refinements=0, warm_duals=None):
        seen.append((request.knee_sequence, None if warm is None else warm.size, cold_fallback))
        return request, None, None, SimpleNamespace(success=False, status="Stand_In", cost=1.0, iterations=0,
                                                    w=np.zeros(0), lam_g=np.zeros(0), lam_x=np.zeros(0))

    def converted(config, candidate, iterates):
        return None if not iterates else (iterates[0][0], np.ones(5), "strike-release")

    monkeypatch.setattr(table_points, "search", search)
    monkeypatch.setattr(table_points, "judge", lambda request, model, problem, solution: _failed(request, solution))
    monkeypatch.setattr(table_points, "_converted_start", converted)
    return seen


def test_a_failed_converted_warm_start_is_not_retried_cold(calls):
    """bent-contact from strike-release's re-cut iterate: solved at the source, then at the
    point, both without the cold fallback (it solved none of df44c21's points)."""
    warm = pack_payload(NEIGHBOUR, [SimpleNamespace(w=np.ones(7)), None])
    gait, results, starts, _ = search_point(KW, POINT, warm)
    assert gait.status == "failed" and len(results) == 2
    assert calls == [("strike-release", 7, False), ("bent-contact", 5, False), ("bent-contact", 5, False)]
    assert starts[1].startswith("warm from the strike-release iterate, converted, of (4 km/h, 0.8 m, -2.15 deg)")


def test_without_any_start_the_search_is_cold(calls):
    """The seed point (no neighbour): no warm start, so ``search`` solves cold by itself."""
    search_point(KW, POINT, None)
    assert calls == [("strike-release", None, True), ("bent-contact", None, True)]


def _git(root, *args):
    subprocess.run(["git", "-C", str(root), "-c", "user.name=t", "-c", "user.email=t@t", *args], check=True,
                   capture_output=True)


def test_the_code_version_is_the_last_commit_of_the_gait_code(tmp_path):
    assert gait_code_version(tmp_path) == "unknown"                    # not a git checkout
    _git(tmp_path, "init", "-q")
    (tmp_path / "ocp").mkdir()
    (tmp_path / "ocp" / "nlp.py").write_text("x = 1\n")
    _git(tmp_path, "add", "ocp/nlp.py")
    _git(tmp_path, "commit", "-q", "-m", "gait code")
    first = gait_code_version(tmp_path)
    assert len(first) == 12 and int(first, 16) >= 0
    (tmp_path / "README.md").write_text("docs\n")                      # not gait code: same version
    _git(tmp_path, "add", "README.md")
    _git(tmp_path, "commit", "-q", "-m", "docs")
    assert gait_code_version(tmp_path) == first
    (tmp_path / "ocp" / "nlp.py").write_text("x = 2\n")                # uncommitted edit: another version
    dirty = gait_code_version(tmp_path)
    assert dirty.startswith(first + "+dirty.") and dirty != first
    _git(tmp_path, "commit", "-q", "-am", "gait change")
    assert gait_code_version(tmp_path) not in (first, dirty)


def test_a_resume_at_another_code_version_is_refused(tmp_path, monkeypatch, capsys):
    settings = table.table_settings(KW)
    assert settings["point_policy"] == POINT_POLICY and settings["gait_code"] == gait_code_version()
    out = tmp_path / "t"
    args = ["--model", "anthropomorphic", "--nodes", "20", "--speeds", "5:5:1", "--step-lengths", "0.7:0.7:1",
            "--workers", "1", "--no-progress", "--no-report", "--out", str(out)]
    monkeypatch.setattr(table, "gait_code_version", lambda: "aaaaaaaaaaaa")
    monkeypatch.setattr(table, "run_table", lambda *a, **k: SimpleNamespace(computed=0, solved=0, failed=0,
                                                                            skipped=0, points_per_second=0.0,
                                                                            interrupted=False))
    assert table.main(args) == 0                                        # creates the store (header, no rows)
    store = table.SweepStore(out / "table.csv", table._grid(table.parser().parse_args(args),
                                                            table.walker_task("anthropomorphic")),
                             table.table_fields(table.walker_task("anthropomorphic")),
                             settings=table.table_settings(TableConfig("anthropomorphic", "hermite-simpson", 20,
                                                                       "thesis")))
    store.append(store.grid.indices()[0], {"status": "failed", "reason": "stand-in"}, None)
    monkeypatch.setattr(table, "gait_code_version", lambda: "bbbbbbbbbbbb")
    with pytest.raises(SystemExit) as exc:
        table.main(args)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "gait_code=aaaaaaaaaaaa" in err[-1] and "gait_code=bbbbbbbbbbbb" in err[-1]
