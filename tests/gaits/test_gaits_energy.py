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


def test_transcription_budget_reproduces_the_cost_and_closes():
    """The budget of the committed gait's transcribed step (its stored points split into the
    knee sequence's phases): the cost terms add up to the stored IPOPT cost, and the balance
    closes to the quadrature's accuracy."""
    from bench.gaits_energy import transcription_audit
    from problems.gaits.step import step_problem

    data = read_gait(GAIT)
    a = data["attrs"]
    request = GaitRequest(model="kneed", slope_deg=float(a["slope_deg"]), speed_kmh=float(a["speed_kmh"]),
                          step_length=float(a["step_length_m"]), knee_sequence=str(a["knee_sequence"]),
                          nodes=int(a["intervals"]))
    model = request.build_model()
    problem = step_problem(request, model, request.intervals)
    counts = [problem.method.n_points(phase.intervals) for phase in problem.phases]
    assert sum(counts) == data["x"].shape[0]
    values = {"P": model.control_vector({k: float(v) for k, v in data["control"].items()})}
    start = 0
    for i, n in enumerate(counts):
        values[f"X{i}"] = data["x"][start:start + n]
        values[f"T{i}"] = data["t"][start + n - 1] - data["t"][start]
        start += n
    audit = transcription_audit(model, problem, values)
    assert sum(audit["cost"].values()) == pytest.approx(float(a["cost"]), rel=1e-6)
    assert abs(audit["residual"]) < 1e-5
    assert audit["periodicity"] < 1e-6


def test_the_free_family_climbs_on_its_torso_alone():
    """README (Uphill): the committed free-family gait at +4.3 deg takes the whole climb from
    the torso spring (gains >= 0), its stance knee absorbing a little; balance closed. The
    file is labelled failed since 5b38376 (its transcription's own x0 re-simulates with
    2.6e-4 > 1e-4); the budget is that of its stored x0, the refined orbit, whose stride is
    periodic."""
    from bench.gaits_energy_table import run_free

    free = run_free()["gait_slope_+4.3.h5"]
    assert free["status"] == "failed" and free["periodicity"] < 1e-6
    assert abs(free["residual"]) < 1e-8
    torso = free["totals"]["torso_spring"] + free["totals"]["torso_damper"]
    assert torso > free["climb"] > 0.5
    assert free["impulse"] < 0.01
    assert free["totals"]["stance_knee_spring"] + free["totals"]["stance_knee_damper"] <= 0.0


def test_stance_knee_spring_work_is_its_energy_change():
    """The stance-knee spring (rest angle 0) is conservative along the step: its work equals
    -kK1 (q_end^2 - q_0^2) / 2, so with kK1 >= 0 a knee that ends the step more bent than it
    began can only absorb energy (README Uphill). Checked on the stored relaxed-bound
    optimum at 5 km/h, 0.8 m, +4.3 deg (kK1 = -4.1: the spring puts energy in)."""
    from bench.gaits_energy import transcription_audit
    from bench.gaits_uphill_energy import _request, load_store
    from ocp.hybrid import step_layout
    from problems.gaits.step import step_problem

    store = load_store(Path(__file__).resolve().parents[2] / "results" / "bench" / "gaits_uphill_energy.npz")
    request = _request("bent-contact", (5.0, 0.8, 4.3))
    model = request.build_model()
    problem = step_problem(request, model, request.intervals)
    values = step_layout(problem).unpack(store["5_0.8_+4.3"]["w"])
    audit = transcription_audit(model, problem, values)
    x0, x_end = np.asarray(values["X0"])[0], np.asarray(values[f"X{len(problem.phases) - 1}"])[-1]
    q0, q_end = x0[1] - x0[2], x_end[1] - x_end[2]
    kK1 = float(np.asarray(values["P"]).ravel()[list(model.control_names).index("kK1")])
    assert kK1 < 0 and q_end > q0 >= 0
    assert audit["totals"]["stance_knee_spring"] == pytest.approx(-kK1 * (q_end ** 2 - q0 ** 2) / 2, rel=1e-5)
    assert audit["totals"]["stance_knee_spring"] > 0.1
