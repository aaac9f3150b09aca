"""Issue 16 item 6: what the table solves, the CLI solves. A single request inside a
table's range starts from the nearest solved point's stored optimum; outside it, or with
another mesh, it starts cold; a failed gait whose solution ended on another mesh than
the requested one is still drawn and written (it crashed in draw_gait_strip before)."""

from __future__ import annotations

import dataclasses

import h5py
import numpy as np
import pytest

from problems.gaits import cyclic
from problems.gaits.gait_file import read_gait, write_gait
from problems.gaits.plots import plot_gait
from problems.gaits.request import GaitRequest
from problems.gaits.step import step_problem
from problems.gaits.stored import nearest_start, read_table, stored_gait, table_config

AW = ["--model", "anthropomorphic", "--nodes", "20"]


@pytest.fixture(scope="module")
def small_table(aw_small_table):
    """table.csv of the session's small AW table (4-5 km/h x 0.6-0.7 m, 20 intervals; tests/gaits/conftest.py)."""
    return aw_small_table[0] / "table.csv"


@pytest.mark.slow
def test_request_inside_the_table_starts_from_the_nearest_solved_point(small_table, tmp_path, capsys):
    out = tmp_path / "g"
    # no --nodes: the search runs on the table's mesh (20 intervals; the walker's default is 80)
    code = cyclic.main(["--model", "anthropomorphic", "--speed", "4.4", "--step-length", "0.64",
                        "--table", str(small_table), "--out", str(out), "--no-plot"])
    assert code == 0
    captured = capsys.readouterr()
    # nearest in grid steps: (4.4-4)^2 + ((0.64-0.6)/0.1)^2 = 0.32 beats 0.52 of (5, 0.6) and (4, 0.7)
    assert "from the nearest solved table point(s) (4, 0.6, 0)" in captured.err
    attrs = read_gait(out / "gait.h5")["attrs"]
    assert attrs["status"] == "solved"
    assert attrs["start"].startswith("warm start from the nearest solved table point(s) (4, 0.6, 0)")
    assert attrs["speed_kmh"] == pytest.approx(4.4, rel=1e-6)
    assert attrs["intervals"] == 20 and attrs["method"] == "hermite-simpson"
    # wall time is the whole command's: at least the reported solve's
    assert attrs["wall_time_s"] >= attrs["solve_time_s"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("extra", [["--speed", "6.0", "--step-length", "0.65"],     # outside the speed range
                                   ["--speed", "4.4", "--step-length", "0.64", "--nodes", "24"]])  # other mesh
def test_table_is_not_used_where_it_cannot_serve(small_table, tmp_path, extra):
    out = tmp_path / "g"
    code = cyclic.main(AW + extra + ["--table", str(small_table), "--out", str(out), "--no-plot"])
    assert code == 0
    assert read_gait(out / "gait.h5")["attrs"]["start"] == "cold start"


@pytest.mark.slow
def test_nearest_start_refuses_fixed_controls_and_overrides(small_table):
    assert nearest_start(small_table, GaitRequest(model="anthropomorphic", speed_kmh=4.4, step_length=0.64,
                                                  nodes=20, fixed_controls={"kappa": 1.0})) is None
    assert nearest_start(small_table, GaitRequest(model="anthropomorphic", speed_kmh=4.4, step_length=0.64,
                                                  nodes=20, params={"foot_radius": 0.2})) is None
    found = nearest_start(small_table, GaitRequest(model="anthropomorphic", speed_kmh=4.9, step_length=0.69, nodes=20))
    assert found is not None and "(5, 0.7, 0)" in found[0]
    (w, solved, (lam_g, lam_x)), = found[1].values()       # the stored optimum's multipliers come along
    assert solved.speed_kmh == 5.0 and solved.step_length == 0.7 and w.ndim == 1
    assert lam_x.shape == w.shape and lam_g.ndim == 1 and lam_g.size > 0 and np.all(np.isfinite(lam_g))


@pytest.mark.slow
def test_stored_multipliers_are_a_valid_warm_start(small_table):
    """Re-solving a table point from its stored optimum with the stored multipliers (the
    CLI's fast path, ``cyclic``'s 3-element start): the same optimum, no more iterations
    than from the iterate alone. (On the AW the cost is 0, its multipliers ~0, so both
    take 1 iteration; on the KW, 23/37 instead of 51/84, bench.gaits_warm.)"""
    from problems.gaits.strategy import search

    request = GaitRequest(model="anthropomorphic", speed_kmh=5.0, step_length=0.7, nodes=20)
    (w, solved, duals), = nearest_start(small_table, request)[1].values()
    plain = search(request, w, solved, cold_fallback=False, refinements=0)[3]
    with_duals = search(request, w, solved, cold_fallback=False, refinements=0, warm_duals=duals)[3]
    assert plain.success and with_duals.success
    assert with_duals.iterations <= plain.iterations, (with_duals.iterations, plain.iterations)
    assert np.max(np.abs(with_duals.w - plain.w)) < 1e-6


def test_payload_multipliers_round_trip():
    """The winner's lam_g/lam_x ride after the iterate blocks; the blocks read as before
    and a payload without them (written before) has none."""
    import types

    from problems.gaits.table_points import pack_payload, unpack_duals, unpack_payload, unpack_payload_sources

    point = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 0.0}
    far = {"speed_kmh": 4.5, "step_length_m": 0.7, "slope_deg": 0.0}
    sols = [None, types.SimpleNamespace(w=np.arange(4.0), lam_g=np.array([1.0, -2.0]), lam_x=np.full(4, 0.5))]
    for carried in ((), [(far, np.ones(3)), None]):
        old = pack_payload(point, sols, carried)
        new = pack_payload(point, sols, carried, winner=1)
        assert unpack_duals(old) is None
        k, lam_g, lam_x = unpack_duals(new)
        assert k == 1 and lam_g.tolist() == [1.0, -2.0] and lam_x.tolist() == [0.5] * 4
        assert repr(unpack_payload_sources(new)) == repr(unpack_payload_sources(old))
        assert unpack_payload(new)[1][1].tolist() == [0.0, 1.0, 2.0, 3.0]


@pytest.mark.slow
def test_failed_gait_on_another_mesh_is_drawn_and_written(small_table, tmp_path):
    """A failed cold search returns its coarse-mesh solution with the fine problem (the
    Kneed Walker's 40-interval first stage); drawing used the problem's times and indexed
    past the solution's states. Reproduced on the AW: a 20-interval solution (the small
    table's stored optimum at 4 km/h, 0.6 m, re-judged without a solve) judged as the gait
    of a 30-interval problem."""
    rows = read_table(small_table)
    k = int(np.flatnonzero((rows["speed_kmh"] == 4.0) & (rows["step_length_m"] == 0.6))[0])
    gait = stored_gait(small_table.parent / "table.warm", rows, k, table_config(rows, "anthropomorphic", k))
    assert gait is not None and gait.status == "solved", gait and gait.reason
    request = gait.request
    fine = dataclasses.replace(request, nodes=30)
    failed = dataclasses.replace(gait, status="failed", reason="test: solution on the coarse mesh",
                                 problem=step_problem(fine, fine.build_model(), 30))
    assert len(failed.times) != len(failed.states)          # the inconsistency that crashed
    model = request.build_model()
    plot_gait(tmp_path / "gait.png", failed, model)
    write_gait(tmp_path / "gait.h5", failed, model, wall_time_s=1.0)
    assert (tmp_path / "gait.png").stat().st_size > 10_000 and (tmp_path / "gait.pdf").exists()
    with h5py.File(tmp_path / "gait.h5") as f:
        assert f.attrs["status"] == "failed"
        assert f["t"].shape == (41,) and f["x"].shape == (41, 4) and f["torques"].shape[0] == 41
        assert np.all(np.diff(f["t"][()]) >= 0)


@pytest.mark.slow
def test_continuation_from_the_default_gait_reaches_the_request():
    goal = GaitRequest(model="anthropomorphic", speed_kmh=4.0, step_length=0.6, nodes=20)
    gait = cyclic.continue_from_default(goal)
    assert gait is not None and gait.status == "solved", gait and gait.reason
    assert gait.request.speed_kmh == 4.0 and gait.request.step_length == 0.6
    assert gait.resim_speed * 3.6 == pytest.approx(4.0, rel=1e-3)


def test_each_knee_sequence_starts_from_its_own_nearest_converged_point(tmp_path):
    """free converged at the nearer point, strike-release only at the farther one: each
    sequence gets the iterate of the nearest point where it converged."""
    import csv
    import types

    from ocp.sweep_store import payload_name
    from problems.gaits.table_points import pack_payload
    from problems.gaits.walkers import walker_task

    kw = walker_task("kneed")  # the table is on the walker's default mesh, as the request
    controls = [f"control_{c}" for c in kw.build_model(0.0, {}).control_names]
    rows = [((3.5, 0.6, 0.0), "free:solved:0.01 strike-release:failed:0.02"),
            ((4.0, 0.6, 0.0), "free:solved:0.02 strike-release:not-judged:0.03")]
    (tmp_path / "table.warm").mkdir()
    with open(tmp_path / "table.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["speed_kmh", "step_length_m", "slope_deg", "status", "candidates", "knee_sequence",
                         "method", "intervals", *controls])
        for k, ((v, l, s), candidates) in enumerate(rows):
            writer.writerow([v, l, s, "solved", candidates, "free", kw.default_method, kw.default_intervals,
                             *[0.1] * len(controls)])
            point = {"speed_kmh": v, "step_length_m": l, "slope_deg": s}
            iterates = [types.SimpleNamespace(w=np.full(3, 10.0 * k + 1)), types.SimpleNamespace(w=np.full(3, 10.0 * k + 2))]
            np.save(tmp_path / "table.warm" / payload_name(point), pack_payload(point, iterates))
    text, starts = nearest_start(tmp_path / "table.csv", GaitRequest(speed_kmh=3.6, step_length=0.6, knee_sequence="auto"))
    assert starts["free"][0][0] == 1.0 and starts["free"][1].speed_kmh == 3.5
    assert starts["strike-release"][0][0] == 12.0 and starts["strike-release"][1].speed_kmh == 4.0
    assert starts["strike-release"][1].knee_sequence == "strike-release"
    assert "free from (3.5, 0.6, 0); strike-release from (4, 0.6, 0)" in text
    # outside the range: no start
    assert nearest_start(tmp_path / "table.csv", GaitRequest(speed_kmh=5.0, step_length=0.6)) is None


@pytest.mark.slow
def test_issue_case_inside_the_committed_kw_table_is_solved(tmp_path):
    """The issue's case: 3.5 km/h, 0.55 m, level (between grid step lengths) from the
    command line as a new user types it, against the committed KW table. Measured at
    04:01 against a 37-point snapshot of the final table: solved, warm from (4, 0.6, 0),
    12.4 s whole command, re-simulation 1.9e-11."""
    import subprocess
    import sys
    from pathlib import Path

    committed = Path(__file__).resolve().parents[2] / "results" / "gaits" / "kneed" / "table.csv"
    if not committed.exists() or "method" not in committed.read_text().splitlines()[0].split(","):
        pytest.skip("no committed KW table with settings columns")
    if nearest_start(committed, GaitRequest(speed_kmh=3.5, step_length=0.55, **_mesh(committed))) is None:
        pytest.skip("the committed KW table has no solved point to start 3.5 km/h, 0.55 m from")
    result = subprocess.run([sys.executable, "-m", "problems.cyclic_gaits", "--speed", "3.5", "--step-length", "0.55",
                             "--knee-sequence", "strike-release",  # the table's sequence on level ground
                             "--out", str(tmp_path), "--no-plot"], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    attrs = read_gait(tmp_path / "gait.h5")["attrs"]
    assert attrs["status"] == "solved" and attrs["start"].startswith("warm start from the nearest solved table point")


def _mesh(path):
    from problems.gaits.stored import table_mesh
    from problems.gaits.walkers import walker_task

    mesh = table_mesh(path)
    return {**mesh, "knee_sequence": walker_task("kneed").default_knee_sequence}
