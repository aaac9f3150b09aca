"""The stride energy audit (bench.gaits_energy) closes its balance: the works of the
springs and dampers written out independently of the model, the knee-strike losses and
the heel strike's kinetic-energy change add up to the climb plus the stored change, on a
committed Kneed Walker gait (+2.15 deg uphill) and on a perturbed, non-cyclic stride."""

from pathlib import Path

import numpy as np
import pytest

from bench.gaits_energy import WORK_TERMS, energy_audit
from problems.gaits.gait_file import read_gait
from problems.gaits.request import GaitRequest

GAIT = Path(__file__).resolve().parents[2] / "results" / "gaits" / "kneed" / "gait_slope_+2.1.h5"


@pytest.fixture(scope="module")
def committed():
    data = read_gait(GAIT)
    a = data["attrs"]
    model = GaitRequest(model="kneed", slope_deg=float(a["slope_deg"]), speed_kmh=float(a["speed_kmh"]),
                        step_length=float(a["step_length_m"])).build_model()
    return model, np.asarray(data["x0"]), model.control_vector({k: float(v) for k, v in data["control"].items()})


def test_balance_closes_on_a_cyclic_gait(committed):
    model, x0, p = committed
    audit = energy_audit(model, x0, p)
    assert audit["periodicity"] < 1e-4
    assert abs(audit["stored_change"]) < 1e-3          # cyclic: nothing stored over the step
    assert audit["climb"] > 0.2                          # 0.7 m at 2.15 deg: 9.81 * 0.7 * sin(2.15 deg) = 0.258
    assert abs(audit["residual"]) < 1e-8
    assert max(seg["mismatch"] for seg in audit["segments"]) < 1e-9
    assert set(audit["totals"]) == set(WORK_TERMS)
    assert audit["collision"] < 0 < audit["impulse"]


def test_balance_closes_off_the_cycle_and_without_push(committed):
    model, x0, p = committed
    names = list(model.control_names)
    q = p.copy()
    q[names.index("iota")] = 0.0
    q[names.index("dK1")] = -0.05                        # an energy-injecting stance-knee damper
    x = x0.copy()
    x[5:] *= 1.02
    audit = energy_audit(model, x, q)
    assert audit["periodicity"] > 1e-3                   # not a cycle: the stored change matters
    assert abs(audit["residual"]) < 1e-8
    assert audit["impulse"] == pytest.approx(0.0, abs=1e-12)
