"""The cyclic-gait CLI on small sizes: file layout, exit statuses, bad input."""

from __future__ import annotations

import re
import subprocess
import sys

import h5py
import numpy as np
import pytest

from problems.gaits import cyclic as cyclic_gaits
from problems.gaits.gait_file import read_gait


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "problems.cyclic_gaits", *args],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_aw_gait_file_layout(tmp_path):
    code = cyclic_gaits.main(["--model", "anthropomorphic", "--speed", "4.5", "--step-length", "0.65",
                              "--nodes", "20", "--out", str(tmp_path)])
    assert code == 0
    gait = read_gait(tmp_path / "gait.h5")
    attrs = gait["attrs"]
    assert attrs["model"] == "anthropomorphic" and attrs["status"] == "solved"
    assert attrs["speed_kmh"] == pytest.approx(4.5, rel=1e-6)
    assert attrs["step_length_m"] == pytest.approx(0.65, rel=1e-6)
    assert attrs["period_s"] == pytest.approx(0.65 / (4.5 / 3.6), rel=1e-6)
    assert attrs["resim_error"] < 1e-4
    for name in ("slope_deg", "cost"):
        assert name in attrs
    assert gait["state_names"] == ["phi1", "phi2", "dphi1", "dphi2"]
    assert gait["x"].shape == (41, 4) and gait["t"].shape == (41,)
    # /x0 is the transcription's first state refined onto the exact orbit
    assert np.allclose(gait["x"][0], gait["x0"], atol=1e-4)
    assert attrs["transcription_error"] < 1e-3
    assert gait["floquet"].shape[1] == 2
    assert set(gait["control"]) == {"kappa", "iota"}
    assert gait["params"]["foot_radius"] == 0.3
    assert (tmp_path / "gait.png").stat().st_size > 10_000
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.slow
def test_fixed_control_and_param_override(tmp_path):
    """--kappa fixes a control; --param changes the model (point feet)."""
    code = cyclic_gaits.main(["--model", "anthropomorphic", "--kappa", "1.0", "--step-length", "0.6",
                              "--speed", "4", "--param", "foot_radius=0", "--nodes", "20",
                              "--out", str(tmp_path), "--no-plot"])
    gait = read_gait(tmp_path / "gait.h5")
    assert gait["control"]["kappa"] == 1.0
    assert gait["params"]["foot_radius"] == 0.0
    # with kappa fixed the square system is over-determined: honest failure or success, never a crash
    assert code in (0, 1)
    assert (gait["attrs"]["status"] == "solved") == (code == 0)


@pytest.mark.parametrize("args,message", [
    (["--speed", "-3"], "speed must be a positive"),
    (["--nodes", "1"], "nodes must be >= 2"),
    (["--param", "knee_height=1"], "unknown parameter"),
    (["--control", "kappa=1"], "unknown control"),
    (["--param", "foot_radius"], "NAME=VALUE"),
    (["--slope", "nan"], "slope must be"),
    (["--model", "anthropomorphic", "--limit-cycle"], "needs every control fixed"),
    (["--workers", "0"], "--workers must be at least 1"),
    # contradictory options (issue 16 item 7)
    (["--param", "slope=0.1", "--slope", "4.3"], "not --param slope"),
    (["--model", "anthropomorphic", "--kappa", "1", "--control", "kappa=2"], "kappa given twice"),
    (["--control", "kH=1", "--control", "kH=2"], "--control kH given twice"),
    (["--param", "foot_radius=0.1", "--param", "foot_radius=0.2"], "--param foot_radius given twice"),
    (["--model", "anthropomorphic", "--kappa", "1", "--iota", "0.1", "--limit-cycle", "--speed", "4"],
     "drop --speed"),
    (["--model", "anthropomorphic", "--kappa", "1", "--iota", "0.1", "--all-cycles", "--step-length", "0.6"],
     "drop --step-length"),
    (["--model", "anthropomorphic", "--knee-sequence", "free"], "applies to a walker with knees"),
    (["--table", "no/such/table.csv"], "no such file"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    """In-process (fast): exit 2, one line on stderr, nothing written."""
    with pytest.raises(SystemExit) as exit_info:
        cyclic_gaits.main([*args, "--out", str(tmp_path / "out")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.strip().count("\n") == 0 and message in err
    assert not (tmp_path / "out").exists()


def test_contradiction_from_the_shell_is_one_line_without_traceback(tmp_path):
    result = run_cli("--param", "slope=0.1", "--slope", "4.3", "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1
    assert "Traceback" not in result.stderr and not (tmp_path / "out").exists()


@pytest.mark.slow
def test_infeasible_target_is_a_reported_failure(tmp_path):
    result = run_cli("--model", "anthropomorphic", "--speed", "30", "--step-length", "0.3",
                     "--nodes", "20", "--out", str(tmp_path), "--no-plot")
    assert result.returncode == 1
    assert "status        failed" in result.stdout
    with h5py.File(tmp_path / "gait.h5") as f:
        assert f.attrs["status"] == "failed"
        reason = f.attrs["reason"]
        assert f.attrs["wall_time_s"] >= f.attrs["solve_time_s"]
    # reasons in the CLI's units, and no comparison that prints equal numbers ('0.0001 > 0.0001')
    assert "m/s" not in reason
    if "speed" in reason:
        assert "km/h" in reason
    for left, right in re.findall(r"(\S+) > (\S+)", reason):
        assert float(left.rstrip(";")) > float(right.rstrip(";")), reason
        assert left.rstrip(";") != right.rstrip(";"), reason


@pytest.mark.slow
# issue 16 item 3 (<= 15 s): since session 13's ladder stage solved the KW table's 5 km/h 0.7 m
# +4.3 deg row for strike-release (cb7cc5c, cost 0.4066) the command reran it from that row (16-19 s
# of a 21.4 s median, b3d3a75); it is now deferred, its table optimum being 6.7 times free's at
# the point (problems.gaits.dominated; python -m bench.gaits_command, results/bench/gaits_main_command.txt)
def test_main_command_starts_from_the_committed_tables(tmp_path):
    """``--slope 4.3`` (issue 16 item 3): free starts from the free-family table's stored
    optimum and multipliers on the fast path, solved in a few iterations on the same
    optimum; strike-release, whose KW-table optimum at the point costs 0.4066, is deferred
    and not rerun since the free gait (0.061) is cheaper than that over the ratio."""
    result = run_cli("--slope", "4.3", "--out", str(tmp_path), "--no-plot")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "strike-release from (5, 0.7, 4.3) km/h, m, deg of" in result.stderr
    assert "knee sequence strike-release: deferred (its optimum at this point in" in result.stderr
    assert "knee sequence strike-release:" not in result.stderr.replace("strike-release: deferred", "")
    assert "strike-release: not rerun, table cost 0.4066" in result.stdout
    gait = read_gait(tmp_path / "gait.h5")
    attrs = gait["attrs"]
    assert attrs["status"] == "solved" and attrs["knee_sequence"] == "free"
    assert "kneed_free" in attrs["start"]
    assert attrs["iterations"] <= 5
    assert abs(attrs["cost"] - 0.0608774) < 1e-6
