"""Why a gait is unstable: the eigenvectors of its stride map in joint coordinates, and
how its largest Floquet multiplier responds to the controller gains.

``python -m problems.gaits.stability GAIT.h5 [GAIT.h5 ...]`` reads gait files written by
``problems.cyclic_gaits`` (exact initial state x0 just after heel strike, controls,
parameters) and prints per gait:

* the Floquet multipliers (eigenvalues of the stride map's Jacobian, central differences
  of re-simulations within the subspace of held knee limits);
* for every multiplier outside the unit circle, its eigenvector in *joint coordinates*
  (Kneed Walker: torso angle phiTo, stance shank angle phiS1, stance-knee flexion
  phiT1 - phiS1, hip angle phiT1 - phiT2, swing-knee flexion phiT2 - phiS2, all rad from
  the slope normal, and their rates), as the share of the vector's squared norm (pose and
  rate of one coordinate together) - which motion grows from step to step;
* a gain scan: each of the stance-knee and torso gains (kK1, dK1, kTo, dTo) is changed
  a little (``GAIN_SCAN_*``), the cycle re-found by Newton's method on the stride map
  (controls otherwise fixed, so speed and step length drift), and its max |multiplier|
  reported - whether a stiffer or more damped knee or torso controller would remove the
  instability (at fixed speed and step length: :mod:`problems.gaits.stable_search`).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import h5py
import numpy as np

from dynamics.walkers import KneedParams, KneedWalker
from ocp.hybrid import step_layout
from problems.common.atomic import atomic_path
from problems.common.cli import Parser, fail, output_problem
from ocp.stride import NoHeelStrike, held_limit_rows, stride, stride_jacobian
from problems.gaits.limit_cycles import JACOBIAN_METHOD, SHOOTING_TOL, _subspace, horizon, newton_cycle
from problems.gaits.step import step_problem

KNEED_JOINTS = ("torso phiTo", "stance shank phiS1", "stance knee phiT1-phiS1", "hip phiT1-phiT2",
                "swing knee phiT2-phiS2")
KNEED_TO_JOINTS = np.array([[1, 0, 0, 0, 0], [0, 0, 1, 0, 0], [0, 1, -1, 0, 0], [0, 1, 0, -1, 0], [0, 0, 0, 1, -1]],
                           dtype=float)
"""Rows: the joint coordinates above as combinations of (phiTo, phiT1, phiS1, phiT2, phiS2)."""
GAIN_SCAN_GAINS = ("kK1", "dK1", "kTo", "dTo")
GAIN_SCAN_FACTORS = (1.1, 1.25, 1.5)
"""A gain of the optimum at or above ``GAIN_SCAN_FLOOR`` is scaled by these factors, in
this order, each continued from the previous setting's cycle."""
GAIN_SCAN_FLOOR = 0.01
GAIN_SCAN_VALUES = (0.01, 0.03, 0.1)
"""A gain of the optimum below ``GAIN_SCAN_FLOOR`` (optimal dampings and some stiffnesses
are ~0) is set to these values instead. Larger changes leave no cycle near an unstable
one: Newton from it diverges (kK1 doubled or kTo x0.5-x10 on the level free gait)."""


@dataclass(frozen=True)
class Mode:
    """One Floquet mode: ``multiplier`` and its eigenvector ``vector`` in full state space
    (nx,), scaled to unit 2-norm."""

    multiplier: complex
    vector: np.ndarray

    def joint_shares(self, to_joints: np.ndarray) -> np.ndarray:
        """Share (sums to 1) of each joint coordinate, pose and rate together, of the
        vector's squared norm after the change of coordinates ``to_joints`` (n_q, n_q)."""
        n_q = to_joints.shape[0]
        v = np.concatenate([to_joints @ self.vector[:n_q], to_joints @ self.vector[n_q:]])
        energy = np.abs(v[:n_q]) ** 2 + np.abs(v[n_q:]) ** 2
        return energy / energy.sum()


def stride_modes(model, x0: np.ndarray, p: np.ndarray, method: str = JACOBIAN_METHOD, **options) -> list[Mode]:
    """Floquet modes of the cycle through ``x0``, largest |multiplier| first; eigenvectors
    of the reduced Jacobian mapped back to the full state space. ``options`` go to the
    simulations (``problems.gaits.limit_cycles.horizon``)."""
    constraints = held_limit_rows(model, x0)
    basis = _subspace(constraints, len(x0))
    jacobian = stride_jacobian(model, x0, p, constraints=constraints, method=method, **options)
    values, vectors = np.linalg.eig(jacobian)
    order = np.argsort(-np.abs(values))
    modes = []
    for k in order:
        v = basis @ vectors[:, k]
        modes.append(Mode(complex(values[k]), v / np.linalg.norm(v)))
    return modes


def pre_impact_vector(model, x0: np.ndarray, p: np.ndarray, mode: Mode, step: float = 1e-6,
                      **options) -> np.ndarray:
    """The mode's perturbation carried to the end of the step, just before heel strike:
    d x_minus along the eigenvector (central differences of re-simulations; real and
    imaginary parts separately for a complex mode), unit 2-norm. At x0 the legs have just
    been relabelled, so this shows the mode on the leg that carried the step."""
    def along(direction: np.ndarray) -> np.ndarray:
        plus = stride(model, x0 + step * direction, p, **options).x_minus
        minus = stride(model, x0 - step * direction, p, **options).x_minus
        return (plus - minus) / (2 * step)

    v = along(mode.vector.real) + (1j * along(mode.vector.imag) if np.any(mode.vector.imag) else 0.0)
    return v / np.linalg.norm(v)


def max_multiplier(model, x0: np.ndarray, p: np.ndarray, **options) -> float:
    """Largest |Floquet multiplier| of the cycle through ``x0`` (central differences)."""
    return float(abs(stride_modes(model, x0, p, **options)[0].multiplier))


def gain_scan(model, x0: np.ndarray, controls: dict[str, float], **options) -> list[dict]:
    """Per gain change (``GAIN_SCAN_*``): the re-found cycle's max |multiplier|, speed
    (m/s) and step length (m), or the reason it was not found. Each gain's settings are
    continued: Newton starts from the previous setting's cycle (the first from ``x0``)."""
    rows = []
    for name in GAIN_SCAN_GAINS:
        start = x0
        base = controls[name]
        values = [base * f for f in GAIN_SCAN_FACTORS] if base >= GAIN_SCAN_FLOOR else list(GAIN_SCAN_VALUES)
        for value in values:
            changed = model.control_vector({**controls, name: value})
            row = {"gain": name, "value": value}
            try:
                x, s, residual = newton_cycle(model, start, changed, **options)
                if residual > SHOOTING_TOL:
                    row["reason"] = f"no cycle nearby (residual {residual:.2g})"
                else:
                    row.update(max_multiplier=max_multiplier(model, x, changed, **options), speed=s.step_length / s.period,
                               step_length=s.step_length)
                    start = x
            except (NoHeelStrike, RuntimeError, np.linalg.LinAlgError) as exc:
                row["reason"] = f"no cycle ({exc})"
            rows.append(row)
    return rows


def read_gait(path: Path):
    """(model, x0, controls dict, knee sequence, summary attrs) of a Kneed Walker gait file."""
    with h5py.File(path, "r") as f:
        if f.attrs["model"] != "kneed":
            raise ValueError(f"{path}: the analysis is for Kneed Walker gaits, got {f.attrs['model']!r}")
        params = KneedParams(**{k: float(v) for k, v in f["params"].attrs.items()})
        controls = {k: float(v) for k, v in f["control"].attrs.items()}
        x0 = np.asarray(f["x0"], dtype=float)
        attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}
    return KneedWalker(params), x0, controls, attrs


def analyse(path: Path, scan: bool = True) -> dict:
    """The analysis of one gait file as a dict (see the module docstring)."""
    model, x0, controls, attrs = read_gait(path)
    options = horizon(float(attrs["period_s"]))
    p = model.control_vector(controls)
    x, s, residual = newton_cycle(model, x0, p, **options)
    modes = stride_modes(model, x, p, **options)
    result = {
        "file": str(path), "knee_sequence": attrs.get("knee_sequence", ""), "slope_deg": attrs["slope_deg"],
        "speed_kmh": attrs["speed_kmh"], "step_length_m": attrs["step_length_m"], "cost": attrs["cost"],
        "residual": residual, "controls": controls,
        "multipliers": [abs(m.multiplier) for m in modes],
        "unstable_modes": [_mode_entry(model, x, p, m, options) for m in modes if abs(m.multiplier) > 1.0],
    }
    if scan:
        result["gain_scan"] = gain_scan(model, x, controls, **options)
    return result


def _mode_entry(model, x0, p, mode: Mode, options: dict) -> dict:
    before = Mode(mode.multiplier, pre_impact_vector(model, x0, p, mode, **options))
    return {"multiplier": [mode.multiplier.real, mode.multiplier.imag],
            "joint_shares": _shares(mode), "pre_impact_joint_shares": _shares(before)}


def _shares(mode: Mode) -> dict[str, float]:
    return dict(zip(KNEED_JOINTS, mode.joint_shares(KNEED_TO_JOINTS).round(4).tolist()))


def survey_table(csv_path: Path, every: int = 10) -> list[dict]:
    """Every ``every``-th solved row of a Kneed Walker gait table, from its stored NLP
    iterate (``problems.gaits.stored``): the exact cycle (Newton from the transcription's
    x0 with the stored controls), its max |multiplier| and the dominant mode's joint
    shares just before heel strike. Rows without a usable payload are skipped."""
    from problems.gaits.stored import read_table, stored_iterate, table_config

    table = read_table(csv_path)
    config = table_config(table, "kneed")
    solved = [k for k in range(len(table["status"])) if table["status"][k] == "solved"][::every]
    rows = []
    for k in solved:
        found = stored_iterate(Path(csv_path).with_suffix(".warm"), table, k, config)
        if found is None:
            continue
        request, w = found
        model = request.build_model()
        values = step_layout(step_problem(request, model, request.intervals)).unpack(w)
        p = np.asarray(values["P"]).ravel()
        options = horizon(float(table["period_s"][k]))
        row = {"speed_kmh": float(table["speed_kmh"][k]), "step_length_m": float(table["step_length_m"][k]),
               "slope_deg": float(table["slope_deg"][k]), "knee_sequence": request.knee_sequence,
               "kK1": float(p[0]), "kTo": float(p[6]), "dTo": float(p[8])}
        try:
            x, _, residual = newton_cycle(model, np.asarray(values["X0"])[0], p, **options)
            top = stride_modes(model, x, p, **options)[0]
            before = Mode(top.multiplier, pre_impact_vector(model, x, p, top, **options))
            row.update(residual=residual, max_multiplier=abs(top.multiplier), pre_impact_joint_shares=_shares(before))
        except (NoHeelStrike, RuntimeError, np.linalg.LinAlgError) as exc:
            row["reason"] = str(exc)
        rows.append(row)
    return rows


def survey_lines(rows: Sequence[dict]) -> list[str]:
    """One line per surveyed gait and a summary of where the dominant mode lives."""
    lines, knee = [], []
    for row in rows:
        where = (f"{row['slope_deg']:+.2f} deg {row['speed_kmh']:.1f} km/h {row['step_length_m']:.1f} m "
                 f"{row['knee_sequence']} kK1 {row['kK1']:.3g} kTo {row['kTo']:.3g} dTo {row['dTo']:.2g}")
        if "max_multiplier" not in row or row["residual"] > SHOOTING_TOL:
            why = row["reason"] if "reason" in row else f"Newton residual {row['residual']:.2g}"
            lines.append(f"{where}: no exact cycle ({why})")
            continue
        shares = row["pre_impact_joint_shares"]
        knee.append(shares[KNEED_JOINTS[2]])
        lines.append(f"{where}: max |multiplier| {row['max_multiplier']:.4g}; before heel strike "
                     + ", ".join(f"{n} {100 * v:.0f} %" for n, v in sorted(shares.items(), key=lambda kv: -kv[1])[:2]))
    if knee:
        largest = sum(1 for r in rows if "pre_impact_joint_shares" in r and r["residual"] <= SHOOTING_TOL
                      and max(r["pre_impact_joint_shares"], key=r["pre_impact_joint_shares"].get) == KNEED_JOINTS[2])
        lines.append(f"stance-knee share of the dominant mode before heel strike: median {100 * np.median(knee):.0f} %, "
                     f"min {100 * np.min(knee):.0f} % over {len(knee)} gaits; the largest share in {largest} of them")
    lines.extend(_by_sequence_lines(rows))
    return lines


def _by_sequence_lines(rows: Sequence[dict]) -> list[str]:
    """Per knee sequence: gaits with an exact cycle, how many are unstable, their median
    max |multiplier| and the median share of the stance knee (and of the torso) in the
    dominant mode before heel strike of the unstable ones."""
    lines = []
    exact = [r for r in rows if "max_multiplier" in r and r["residual"] <= SHOOTING_TOL]
    for sequence in sorted({r["knee_sequence"] for r in exact}):
        here = [r for r in exact if r["knee_sequence"] == sequence]
        unstable = [r for r in here if r["max_multiplier"] > 1.0]
        line = (f"{sequence}: {len(unstable)} of {len(here)} unstable, max |multiplier| median "
                f"{np.median([r['max_multiplier'] for r in here]):.3g}")
        if unstable:
            knee = [r["pre_impact_joint_shares"][KNEED_JOINTS[2]] for r in unstable]
            torso = [r["pre_impact_joint_shares"][KNEED_JOINTS[0]] for r in unstable]
            line += (f"; unstable modes before heel strike: stance knee median {100 * np.median(knee):.0f} % "
                     f"(range {100 * min(knee):.0f}-{100 * max(knee):.0f} %), torso median {100 * np.median(torso):.0f} %")
        lines.append(line)
    return lines


def report_lines(result: dict) -> list[str]:
    """Human-readable lines of one analysis."""
    lines = [f"{result['file']}: {result['knee_sequence']}, slope {result['slope_deg']:g} deg, "
             f"{result['speed_kmh']:.3g} km/h, {result['step_length_m']:.3g} m, cost {result['cost']:.4g}, "
             f"cycle residual {result['residual']:.1e}",
             "  |multipliers| " + ", ".join(f"{m:.3g}" for m in result["multipliers"])]
    for mode in result["unstable_modes"]:
        re, im = mode["multiplier"]
        lines.append(f"  mode {complex(re, im):.3g} (|{abs(complex(re, im)):.3g}|)")
        for label, key in (("after heel strike", "joint_shares"), ("before heel strike", "pre_impact_joint_shares")):
            shares = sorted(mode[key].items(), key=lambda kv: -kv[1])
            lines.append(f"    {label}: " + ", ".join(f"{name} {100 * share:.0f} %" for name, share in shares[:3]))
    for row in result.get("gain_scan", []):
        what = (f"max |multiplier| {row['max_multiplier']:.3g}, {row['speed'] * 3.6:.3g} km/h, {row['step_length']:.3g} m"
                if "max_multiplier" in row else row["reason"])
        lines.append(f"  {row['gain']} = {row['value']:.3g}: {what}")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.gaits.stability", description=__doc__.split("\n\n")[0])
    parser.add_argument("gaits", nargs="*", type=Path, help="Kneed Walker gait files (gait.h5 of problems.cyclic_gaits)")
    parser.add_argument("--table", type=Path, help="also survey the solved rows of this KW table.csv (stored iterates)")
    parser.add_argument("--every", type=int, default=10, help="survey every N-th solved table row (default 10)")
    parser.add_argument("--json", type=Path, help="also write the analyses to this JSON file (written atomically)")
    parser.add_argument("--no-scan", action="store_true", help="skip the gain scan (multipliers and modes only)")
    args = parser.parse_args(argv)
    missing = [str(g) for g in args.gaits + ([args.table] if args.table else []) if not g.is_file()]
    if not args.gaits and not args.table:
        fail("give gait files and/or --table")
    if args.every < 1:
        fail(f"--every must be >= 1, got {args.every}")
    if missing:
        fail(f"no such file: {', '.join(missing)}")
    if args.json and (problem := output_problem(args.json)):
        fail(problem)
    results = []
    for path in args.gaits:
        try:
            results.append(analyse(path, scan=not args.no_scan))
        except (ValueError, KeyError, OSError) as exc:
            fail(f"{path}: {exc}")
        print("\n".join(report_lines(results[-1])), flush=True)
    if args.table:
        survey = survey_table(args.table, args.every)
        print("\n".join(survey_lines(survey)), flush=True)
        results.append({"table": str(args.table), "every": args.every, "survey": survey})
    if args.json:
        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
