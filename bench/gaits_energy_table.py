"""Energy budgets of committed Kneed Walker gaits (parts ``table``, ``free`` and ``bounded``
of ``bench.gaits_uphill_energy``): every solved gait of the committed KW table (medians
per slope), the committed free-family gaits, and strike-release under the walker's
bounds continued from the table's 5 km/h 0.7 m +2.15 deg optimum to +2.7 deg. Energies
per step in J/kg (``bench.gaits_energy``)."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from bench.gaits_energy import audit_summary, energy_audit, transcription_audit
from ocp.hybrid import build_step_nlp, step_layout
from ocp.nlp_derivatives import exact_derivatives
from ocp.solve import SolverOptions
from problems.gaits.gait_file import read_gait
from problems.gaits.judge import judge
from problems.gaits.request import GaitRequest
from problems.gaits.step import step_problem
from problems.gaits.stored import read_table, stored_duals, stored_iterate, table_config
from problems.gaits.strategy import WARM_OPTIONS, CappedSolver, nlp_parameters


TABLE = Path(__file__).resolve().parents[1] / "results" / "gaits" / "kneed" / "table.csv"
TABLE_TERMS = {"torso": ("torso_spring", "torso_damper"), "stance knee": ("stance_knee_spring", "stance_knee_damper"),
               "swing knee": ("swing_knee_spring", "swing_knee_damper"), "hip": ("hip_spring",)}


def run_table(table_csv: Path = TABLE) -> dict:
    """``by_slope``: per slope (deg) of the table's solved rows how many, and the median per
    step of the climb, each joint's work, the impulse, the collision, the knee strikes,
    the impulse's share of the cost, and the largest balance residual; ``bent_contact``:
    per solved bent-contact gait the stance knee's work per phase and the knee strikes."""
    table = read_table(table_csv)
    config = table_config(table, "kneed")
    by_slope: dict[str, list[dict]] = {}
    bent: dict[str, dict] = {}
    for k in range(len(table["status"])):
        found = stored_iterate(table_csv.with_suffix(".warm"), table, k, config) \
            if table["status"][k] == "solved" else None
        if found is None:
            continue
        request, w = found
        model = request.build_model()
        problem = step_problem(request, model, request.intervals)
        audit = transcription_audit(model, problem, step_layout(problem).unpack(w))
        by_slope.setdefault(f"{float(table['slope_deg'][k]):+g}", []).append(audit)
        if request.knee_sequence == "bent-contact":
            point = f"{request.speed_kmh:g}_{request.step_length:g}_{request.slope_deg:+g}"
            bent[point] = dict(knee_at_contact_deg=float(table["knee_at_contact_deg"][k]), climb=audit["climb"],
                               stance_knee=[ph["work"]["stance_knee_spring"] + ph["work"]["stance_knee_damper"]
                                            for ph in audit["phases"]],
                               knee_strikes=audit["limit_strikes"], impulse=audit["impulse"],
                               collision=audit["collision"])
    out = {}
    for slope, audits in sorted(by_slope.items(), key=lambda kv: float(kv[0])):
        row = dict(gaits=len(audits), climb=float(np.median([a["climb"] for a in audits])))
        for joint, terms in TABLE_TERMS.items():
            row[joint] = float(np.median([sum(a["totals"][t] for t in terms) for a in audits]))
        for name in ("impulse", "collision", "limit_strikes"):
            row[name] = float(np.median([a[name] for a in audits]))
        row["impulse_cost_share"] = float(np.median([a["cost"]["impulse"] / sum(a["cost"].values()) for a in audits]))
        row["max_residual"] = float(max(abs(a["residual"]) for a in audits))
        out[slope] = row
    return {"by_slope": out, "bent_contact": bent}


FREE_GAITS = TABLE.parents[1] / "kneed_free"


def run_free(directory: Path = FREE_GAITS) -> dict:
    """Per committed free-family gait file: its controls, stance-knee bend at the start and
    end of the step, and the simulated stride's energy budget."""
    out = {}
    for path in sorted(directory.glob("gait_slope_*.h5")):
        data = read_gait(path)
        a = data["attrs"]
        request = GaitRequest(model="kneed", slope_deg=float(a["slope_deg"]), speed_kmh=float(a["speed_kmh"]),
                              step_length=float(a["step_length_m"]))
        model = request.build_model()
        controls = {k: float(v) for k, v in data["control"].items()}
        x = np.asarray(data["x"])
        out[path.name] = dict(status=str(a["status"]), cost=float(a["cost"]), controls=controls,
                              stance_knee_start_rad=float(x[0, 1] - x[0, 2]),
                              stance_knee_end_rad=float(x[-1, 1] - x[-1, 2]),
                              **audit_summary(energy_audit(model, data["x0"], model.control_vector(controls))))
    return out


BOUNDED_CHAIN = ((5.0, 0.7, 2.15), (5.0, 0.7, 2.7))
BOUNDED_CAP_S = 45.0


def run_bounded(table_csv: Path = TABLE, chain=BOUNDED_CHAIN) -> list[dict]:
    """Per step (warm from the previous optimum and its multipliers, on a freshly built NLP
    under the walker's bounds): IPOPT's result, the judge's verdict, the controls, the
    torso lean and the energy budget; the chain stops at its first step that does not
    converge."""
    table = read_table(table_csv)
    config = table_config(table, "kneed")
    k = next(k for k in range(len(table["status"]))
             if (table["speed_kmh"][k], table["step_length_m"][k], table["slope_deg"][k]) == chain[0])
    seed, w0 = stored_iterate(table_csv.with_suffix(".warm"), table, k, config)
    duals0 = stored_duals(table_csv.with_suffix(".warm"), table, k, config).get(seed.knee_sequence)
    options = SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS))
    rows = []
    problem = dataclasses.replace(step_problem(seed, seed.build_model(), seed.intervals), slope_parameter=True)
    nlp = build_step_nlp(problem)
    solver = CappedSolver(nlp, exact_derivatives(nlp), options)
    w, duals = w0, duals0
    for point in chain:
        r = dataclasses.replace(seed, speed_kmh=point[0], step_length=point[1], slope_deg=point[2])
        model = r.build_model()
        start = time.perf_counter()
        solution = solver.solve(w, nlp_parameters(r), BOUNDED_CAP_S, duals)
        own = dataclasses.replace(step_problem(r, model, r.intervals), control_bounds=problem.control_bounds)
        gait = judge(r, model, own, solution)
        rows.append(dict(point=list(point), knee_sequence=r.knee_sequence,
                         ipopt_status=solution.status, iterations=solution.iterations,
                         wall_s=time.perf_counter() - start, cost=solution.cost, judge=gait.status,
                         reason=gait.reason, controls=gait.controls,
                         torso_lean_deg=float(-(np.degrees(np.mean(gait.states[:, 0])) + point[2])),
                         budget=transcription_audit(model, own, solution.values)))
        if not solution.success:
            break
        w, duals = solution.w, (solution.lam_g, solution.lam_x)
    return rows
