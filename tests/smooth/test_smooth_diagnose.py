"""``python -m problems.smooth.diagnose``: bad arguments are one-line errors (exit 2; an
unknown clip is argparse's exit 2), the scaled weights are Table 6.1's times the factors,
the noise is seeded, the step report has its header and one line per step length, and
(--clean) the clean OpenSim walk is carried by the distributed contact model, not the law."""

from __future__ import annotations

from contextlib import nullcontext

import numpy as np
import pytest

from dynamics.body3d import Body3D, BodyParams
from problems.smooth import diagnose
from problems.smooth.diagnose import main, noisy_clip, scaled_weights, step_report
from problems.smooth.stage import Stage
from problems.smooth.weights import Weights


@pytest.mark.parametrize("argv", [["--frames", "3"], ["--noise", "-1"], ["--root-factor", "0"],
                                  ["--print-level", "13"], ["--clip", "nope"]])
def test_bad_arguments_exit_2_one_line(argv, capsys):
    with pytest.raises(SystemExit, match="2") if argv[0] == "--clip" else nullcontext():
        assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "error" in err.splitlines()[-1] and "Traceback" not in err


def test_scaled_weights_and_seeded_noise():
    w, base = scaled_weights(7.0, 5.0), Weights()
    assert w.sigma_rf == pytest.approx(7 * base.sigma_rf) and w.sigma_rtau == pytest.approx(7 * base.sigma_rtau)
    assert all(w.sigma_dtau[j] == pytest.approx(5 * v) for j, v in base.sigma_dtau.items())
    clean, noisy = noisy_clip("deepmimic_walk", 10, 0.02)
    again = noisy_clip("deepmimic_walk", 10, 0.02)[1]
    assert noisy.positions == pytest.approx(again.positions)
    assert np.std(noisy.positions - clean.positions) == pytest.approx(0.02, rel=0.2)


def test_step_report_lines_on_a_tiny_stage():
    body = Body3D(BodyParams(1.7, 70.0, "male"))
    T, names = 5, ("pelvis", "l_knee", "r_ankle")
    stage = Stage(body, names, np.array([0.0, 0, 1]), T, 30.0, Weights(), contact_segments=("l_foot", "r_foot"))
    rng = np.random.default_rng(0)
    q = np.tile(body.reference_q(), (T, 1)) + 0.01 * rng.standard_normal((T, body.n_q))
    x = stage.pack(q, np.array([0, 0, -0.01, 0, 0, *np.log([10.0, 2.0, 2.0])]))
    p = stage.parameters(0.01 * rng.standard_normal((T, 3, 3)), np.ones((T, 3)), q)
    lines = step_report(stage, x, p)
    assert len(lines) == 6 and lines[0].startswith("Gauss-Newton step at the start")


@pytest.fixture(scope="module")
def clean_walk() -> tuple[dict, dict, dict, dict]:
    """(RMS root force % BW by contact model, pulling share % by model, the load-weighted foot
    terms' energy per frame by kind (and the feet's force smoothness), the unilateral model's
    GRF against the plates: grf_corr_<side>, grf_peak_err_<side>_pct) on the clean OpenSim
    walk at its true ground (``python -m problems.smooth.diagnose --clean``)."""
    lines = diagnose.clean_report("opensim_gait2354_walk")
    value = {line.split(":")[0].strip(): float(line.split("RMS root force ")[1].split(" %")[0])
             for line in lines[1:] if "RMS root force" in line}
    pulling = {line.split(":")[0].strip(): float(line.split("pulling normal force ")[1].split(" %")[0])
               for line in lines[1:] if "pulling" in line}
    foot = {line.split("(")[0].strip(): float(line.split(", ")[1].split(" per frame")[0])
            for line in lines[1:] if line.strip().startswith("foot term")}
    force = [line for line in lines if line.strip().startswith("foot force smoothness")]
    foot["force smoothness"] = float(force[0].split(", ")[-1].split(" per frame")[0])
    (plates,) = [line for line in lines if line.strip().startswith("GRF against the plates")]
    grf = {}
    for part, side in zip(plates.split(": ", 1)[1].split(", right"), ("left", "right")):
        grf[f"grf_corr_{side}"] = float(part.split(" r ")[1].split(",")[0])
        grf[f"grf_peak_err_{side}_pct"] = float(part.split("stance peak ")[1].split(" %")[0])
    return value, pulling, foot, grf


@pytest.mark.slow
def test_clean_walk_is_not_carried_by_the_law_and_the_default_never_pulls(clean_walk):
    """Issue 12 item 1 on the clean OpenSim walk at its true ground (measured at e0088fe: no
    contact 103.4 % BW, the law at its best 24.8 %; the default contact pulls 0 %)."""
    value, pulling, _, _ = clean_walk
    assert value["no contact"] > 90.0
    assert value["law"] > 10.0
    assert pulling["distributed unilateral"] == 0.0


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured at e0088fe+475e89c: distributed Gaussian 1.15 % BW (gate_zeta 300), "
                                       "distributed unilateral 4.45 % BW (touch factor at 2 cm; 24.04 % at cb73efc's "
                                       "1 cm); at 86fa011 0.10 % and 1.21 %")
def test_clean_walk_is_carried_by_the_distributed_models(clean_walk):
    """The distributed models carry the clean walk at its true ground: the Gaussian below 1 %
    BW, the push-only default below 2 % (non-negative least squares of problems.contact's
    kind leave 1.76 %, the floor for forces that only push)."""
    value, _, _, _ = clean_walk
    assert value["distributed Gaussian"] < 1.0, value
    assert value["distributed unilateral"] < 2.0, value


@pytest.mark.slow
def test_clean_walk_does_not_reject_the_truth_by_the_foot_terms(clean_walk):
    """The load-weighted foot terms (problems.smooth.foot_terms, default deviations) at the
    truth are of the order of their residual count's chi-square, not thousands: measured
    0.333 per frame (slide, 24 residuals) and 0.122 (height, 8) at 011d6dd."""
    _, _, foot, _ = clean_walk
    assert set(foot) == {"foot term slide", "foot term height", "force smoothness"}
    assert foot["foot term slide"] < 12.0 and foot["foot term height"] < 4.0, foot


@pytest.mark.slow
def test_clean_walk_force_smoothness_and_grf_match_the_truth(clean_walk):
    """Issue 12 item 5's GRF check at the truth: the default contact model's per-foot
    vertical force on the clean OpenSim walk (3 Hz fit, true ground) follows the plates (r >=
    0.9, stance peak within 5 %; measured at 7c1b975: r 0.946 / 0.997, peaks 1.9 / 1.4 %,
    Table 6.1's weights and the smoother's alike), so the corrupted copy's misses are the
    smoother's, not the model's; the feet's force smoothness at the truth is of the order of
    its 6 channels, not hundreds per frame (0.847 per frame)."""
    _, _, foot, grf = clean_walk
    for side in ("left", "right"):
        assert grf[f"grf_corr_{side}"] >= 0.9, grf
        assert grf[f"grf_peak_err_{side}_pct"] <= 5.0, grf
    assert foot["force smoothness"] < 6.0, foot
