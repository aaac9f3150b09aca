"""``python -m problems.smooth.calibrate``: the smoother's calibrated defaults are the values
the command computes on its training clip (sigma_e, sigma_pdot, the ankle pronation's sigma_dtau), and the output names them."""

from __future__ import annotations

import pytest

from problems.smooth import calibrate
from problems.smooth.weights import CALIBRATED_SIGMA_DTAU_ARMS
from problems.smooth.smoother import CALIBRATED_SIGMA_DTAU_PRON, CALIBRATED_SIGMA_E, CALIBRATED_SIGMA_PDOT, SmoothOptions


def _printed(out: str) -> dict:
    """{"sigma_dtau": {joint: value}, "sigma_pdot": value, "sigma_e": value} from the command's output."""
    lines = {line.split(" ", 1)[0]: line for line in out.splitlines()}
    dtau = lines["sigma_dtau"].split(": ", 1)[1].split(", ")
    pdot, e = lines["sigma_pdot"].split(", ")
    return {"sigma_dtau": {k: float(v) for k, v in (item.split(" ") for item in dtau)},
            "sigma_pdot": float(pdot.split(" ")[1]), "sigma_e": float(e.split(" ")[1])}


@pytest.mark.slow
def test_defaults_are_the_training_clips_values(capsys):
    assert calibrate.main([]) == 0
    out = capsys.readouterr().out
    assert "training clip: first 39 frames of deepmimic_walk" in out
    # the values as the command prints them (4 significant digits; the checks below are to
    # 1-3 %): calibrate.calibrate() again would repeat the fit and the energy build
    values = _printed(out)
    assert values["sigma_e"] == pytest.approx(CALIBRATED_SIGMA_E, rel=0.01)        # 0.01499
    assert values["sigma_pdot"] == pytest.approx(CALIBRATED_SIGMA_PDOT, rel=0.02)  # 0.8085
    assert set(values["sigma_dtau"]) == set(SmoothOptions().weights.sigma_dtau)
    w = SmoothOptions().weights
    assert (w.sigma_e, w.sigma_pdot) == (CALIBRATED_SIGMA_E, CALIBRATED_SIGMA_PDOT)
    pron = (values["sigma_dtau"]["l_ankle_pron"] + values["sigma_dtau"]["r_ankle_pron"]) / 2
    assert pron == pytest.approx(CALIBRATED_SIGMA_DTAU_PRON, rel=0.03)                # 0.1469
    assert w.sigma_dtau["l_ankle_pron"] == w.sigma_dtau["r_ankle_pron"] == CALIBRATED_SIGMA_DTAU_PRON
    for joint, value in CALIBRATED_SIGMA_DTAU_ARMS.items():                          # 0.176, 0.037
        mean = (values["sigma_dtau"][f"l_{joint}"] + values["sigma_dtau"][f"r_{joint}"]) / 2
        assert mean == pytest.approx(value, rel=0.02)                                  # 0.1763, 0.03738
        assert w.sigma_dtau[f"l_{joint}"] == w.sigma_dtau[f"r_{joint}"] == value
    assert w.sigma_dtau["l_hip"] == w.sigma_dtau["lumbar"] == 0.1                    # Table 6.1
