"""The report of a gait table: LaTeX table, thesis-style figures, fits and findings,
rebuilt from ``table.csv`` and its stored optima alone (nothing is solved).

``table.tex`` (needs ``\\usepackage{booktabs,longtable}``): the solved points sorted by
slope, speed and step length with a caption, a label, units in the headers and a fixed
precision per column, then the failed points with their reasons in a table of their own.
Anthropomorphic Walker: Fig. 3.3 (kappa and iota over speed and step length) and Fig. 3.4
(iota against the pre-collision leg velocities with the least-squares bilinear fit
iota ~ c0 + c1 v1 + c2 v2 + c3 v1 v2 and its R^2, the mean of the tracker's prior).
Kneed Walker: the spring parameters against slope, Fig. 3.3-style panels of the controls
and gait quantities over the whole speed x step-length grid at every slope, stick figures
of the gaits over the grid, and the three Fig. 4.2 gaits (uphill, level, downhill) drawn
from the table's stored optima (:mod:`problems.gaits.stored`). ``summary.json`` holds the
counts, settings, whole-command wall times (``runs.csv``) and findings.
"""

from __future__ import annotations

import csv
import functools
import json
import math
from pathlib import Path
from types import MappingProxyType
from typing import Sequence

import numpy as np

from ocp.grid import Grid
from problems.common.atomic import atomic_path
from problems.common.figures import figure, save_figure, subplots
from problems.gaits.gait_file import write_gait
from problems.gaits.latex import LATEX_COLUMNS, write_latex
from problems.gaits.plots import draw_gait_strip, plot_gait
from problems.gaits.stick_figure import draw_ground, draw_walker
from problems.gaits.stored import bound_activity, read_table, stored_gait, stored_states, table_config
from problems.gaits.table_points import AXES, control_fields
from problems.gaits.walkers import AnthropomorphicTask, KneedTask, WalkerTask

FIG42 = MappingProxyType({"speed_kmh": 5.0, "step_length_m": 0.7})
# the passive-element lower bounds (kK1, dK1, dTo >= 0) that stop the thesis family uphill
# (python -m bench.gaits_uphill): how many optima sit on them decides whether relaxing is cheap
UPHILL_BOUNDS = ("kK1", "dK1", "dTo")
SETTING_COLUMNS = ("method", "intervals", "knee_sequence_setting", "max_iter", "max_point_s", "ipopt_tol",
                   "ipopt_constraint_tol", "resim_tol", "target_rtol", "package_version", "control_bounds",
                   "gait_code", "point_policy")

__all__ = ["LATEX_COLUMNS", "read_table", "write_report", "bilinear_fit"]

LABELS = MappingProxyType({
    "control_kK1": (r"stance-knee stiffness $\kappa_{K1}$", "N m/rad/kg"),
    "control_dK1": (r"stance-knee damping $d_{K1}$", "N m s/rad/kg"),
    "control_kK2": (r"swing-knee stiffness $\kappa_{K2}$", "N m/rad/kg"),
    "control_dK2": (r"swing-knee damping $d_{K2}$", "N m s/rad/kg"),
    "control_phi0K2": (r"swing-knee rest angle $\phi^0_{K2}$", "rad"),
    "control_kH": (r"hip stiffness $\kappa_H$", "N m/rad/kg"),
    "control_kTo": (r"torso stiffness $\kappa_{To}$", "N m/rad/kg"),
    "control_phi0To": (r"torso rest angle $\phi^0_{To}$", "rad"),
    "control_dTo": (r"torso damping $d_{To}$", "N m s/rad/kg"),
    "control_iota": (r"toe-off impulse $\iota$", "N s/kg"),
    "control_kappa": (r"hip stiffness $\kappa$", "N m/rad/kg"),
    "knee_at_contact_deg": ("swing-knee bend at contact", "deg"),
    "torso_lean_deg": ("forward torso lean", "deg"),
    "cost": ("cost $E$ (4.9)", "(N m/kg)$^2$ torque + impulse terms"),
    "max_floquet": (r"$\log_{10}\max|\lambda|$ (Floquet)", "1"),
})


def bilinear_fit(v1: np.ndarray, v2: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    """Least squares y ~ c0 + c1 v1 + c2 v2 + c3 v1 v2; returns (c, R^2)."""
    basis = np.column_stack([np.ones_like(v1), v1, v2, v1 * v2])
    c, *_ = np.linalg.lstsq(basis, y, rcond=None)
    residual = y - basis @ c
    r2 = 1.0 - float(residual @ residual) / float(((y - y.mean()) ** 2).sum())
    return c, r2


def _label(name: str) -> str:
    text, unit = LABELS.get(name, (name, ""))
    return f"{text} ({unit})" if unit and unit != "1" else text


def _grid_image(table, mask, value):
    speeds = np.unique(table["speed_kmh"])
    lengths = np.unique(table["step_length_m"])
    Z = np.full((len(lengths), len(speeds)), np.nan)
    for k in np.nonzero(mask)[0]:
        Z[np.searchsorted(lengths, table["step_length_m"][k]), np.searchsorted(speeds, table["speed_kmh"][k])] = value[k]
    return speeds, lengths, Z


def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centre values (for pcolormesh)."""
    if len(values) == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    mid = 0.5 * (values[1:] + values[:-1])
    return np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])


@functools.singledispatch
def walker_figures(walker: WalkerTask, out: Path, table, solved, summary: dict) -> None:
    """The walker's figures and findings (into ``summary``), chosen by the task object's type."""
    raise NotImplementedError(f"no report figures for {type(walker).__name__}")


@walker_figures.register
def aw_report(walker: AnthropomorphicTask, out: Path, table, solved, summary: dict) -> None:
    """Fig. 3.3 (kappa, iota over speed and step length) and Fig. 3.4 (bilinear fit of iota)."""
    fig, axes = subplots(1, 2, figsize=(11, 4.5))
    for ax, name in zip(axes, ("control_kappa", "control_iota")):
        speeds, lengths, Z = _grid_image(table, solved, table[name])
        cs = ax.contourf(speeds, lengths, Z, levels=15, cmap="viridis")
        ax.contour(speeds, lengths, Z, levels=15, colors="k", linewidths=0.4)
        fig.colorbar(cs, ax=ax, label=_label(name))
        failed = ~solved
        ax.plot(table["speed_kmh"][failed], table["step_length_m"][failed], "rx", ms=6, label="failed point")
        ax.set(xlabel="speed (km/h)", ylabel="step length (m)", title=f"optimal {LABELS[name][0]}")
        if failed.any():
            ax.legend(loc="upper left", fontsize=9)
    fig.suptitle("Anthropomorphic Walker: optimal controls over speed and step length (thesis Fig. 3.3)")
    fig.tight_layout()
    save_figure(fig, out / "fig3_3_controls.png")

    v1, v2, iota = table["pre_impact_dphi_stance"][solved], table["pre_impact_dphi_swing"][solved], table["control_iota"][solved]
    c, r2 = bilinear_fit(v1, v2, iota)
    summary["iota_bilinear_fit"] = {"coefficients_c0_c1_c2_c3": c.tolist(), "r2": r2,
                                    "model": "iota = c0 + c1*dphi1_minus + c2*dphi2_minus + c3*dphi1_minus*dphi2_minus"}
    fig = figure(figsize=(7.5, 6))
    ax = fig.add_subplot(projection="3d")
    ax.scatter(v1, v2, iota, c=iota, cmap="viridis", s=14, label="solved gaits")
    g1, g2 = np.meshgrid(np.linspace(v1.min(), v1.max(), 20), np.linspace(v2.min(), v2.max(), 20))
    ax.plot_wireframe(g1, g2, c[0] + c[1] * g1 + c[2] * g2 + c[3] * g1 * g2, color="0.4", lw=0.5, label="bilinear fit")
    ax.set(xlabel=r"stance leg $\dot\phi_1^-$ (rad/s)", ylabel=r"swing leg $\dot\phi_2^-$ (rad/s)",
           zlabel=r"impulse $\iota$ (N s/kg)",
           title=f"toe-off impulse against the pre-collision velocities (thesis Fig. 3.4)\n"
                 f"bilinear fit $R^2$ = {r2:.4f}")
    ax.legend(loc="upper left", fontsize=9)
    save_figure(fig, out / "fig3_4_impulse_fit.png")


@walker_figures.register
def kw_report(walker: KneedTask, out: Path, table, solved, summary: dict) -> None:
    """Controls, knee at contact and torso lean against slope; panels over the grid; the
    gaits over the grid as stick figures; the three Fig. 4.2 gaits."""
    controls = list(control_fields(walker))      # not the settings column control_bounds
    slopes = np.unique(table["slope_deg"])
    names = controls + ["knee_at_contact_deg", "torso_lean_deg"]
    fig, axes = subplots(3, 4, figsize=(15, 10))
    stats = {}
    for ax, name in zip(axes.ravel(), names):
        med, lo, hi = [], [], []
        for s in slopes:
            v = table[name][solved & (table["slope_deg"] == s)]
            med.append(np.median(v) if v.size else np.nan)
            lo.append(np.percentile(v, 25) if v.size else np.nan)
            hi.append(np.percentile(v, 75) if v.size else np.nan)
        ax.fill_between(slopes, lo, hi, alpha=0.3, label="interquartile range")
        ax.plot(slopes, med, "o-", label="median")
        ax.set(xlabel="slope (deg, uphill positive)", ylabel=_label(name), title=LABELS.get(name, (name,))[0])
        stats[name] = {f"{s:g}": m for s, m in zip(slopes, med)}
    axes.ravel()[0].legend(fontsize=8)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.suptitle("Kneed Walker: optimal parameters against slope (median and interquartile range over "
                 "speed and step length, solved points)")
    fig.tight_layout()
    save_figure(fig, out / "kw_params_vs_slope.png")
    summary["median_by_slope"] = stats
    summary["by_slope"] = _slope_counts(table, solved, slopes)
    kK2 = table["control_kK2"][solved]
    summary["swing_knee_stiffness_range"] = [float(kK2.min()), float(kK2.max())] if kK2.size else None
    _grid_panels(out / "kw_grid_controls.png", table, solved,
                 ["control_kK1", "control_kK2", "control_kH", "control_kTo", "control_iota"],
                 "Kneed Walker optimal controls over speed and step length at each slope (x: failed point)")
    _grid_panels(out / "kw_grid_gait.png", table, solved,
                 ["knee_at_contact_deg", "torso_lean_deg", "cost", "max_floquet"],
                 "Kneed Walker gaits over speed and step length at each slope (x: failed point)")
    config = table_config(table, walker.name)
    summary["control_bounds"] = bound_activity(out / "table.warm", table, walker, group=UPHILL_BOUNDS)
    _gaits_over_grid(out / "kw_gaits_grid.png", out, table, solved, config)
    fig42(out, table, solved, summary, config)


def _slope_counts(table, solved, slopes) -> dict[str, dict]:
    """Per slope: points, solved, solved per knee sequence (the thesis setting's per-point
    choice), stable gaits and the median max |Floquet multiplier| of the solved."""
    counts = {}
    for s in slopes:
        here = table["slope_deg"] == s
        ok = solved & here
        sequences = table["knee_sequence"][ok] if "knee_sequence" in table else np.array([], dtype=str)
        floquet = table["max_floquet"][ok]
        counts[f"{s:g}"] = {"points": int(here.sum()), "solved": int(ok.sum()),
                            "solved_by_knee_sequence": {str(q): int(np.sum(sequences == q)) for q in np.unique(sequences)},
                            "stable": int(np.sum(table["stable"][ok] > 0)),
                            "median_max_floquet": float(np.median(floquet)) if floquet.size else None}
    return counts


def _grid_panels(path: Path, table, solved, names: Sequence[str], title: str) -> None:
    """Rows: slopes; columns: quantities as images over speed x step length, one colour
    scale per quantity; failed points crossed."""
    slopes = np.unique(table["slope_deg"])[::-1]
    fig, axes = subplots(len(slopes), len(names), figsize=(3.2 * len(names) + 1, 2.5 * len(slopes) + 1.6),
                         squeeze=False, sharex=True, sharey=True, layout="constrained")
    for j, name in enumerate(names):
        value = np.log10(table[name]) if name == "max_floquet" else table[name]
        finite = value[solved & np.isfinite(value)]
        lo, hi = (np.percentile(finite, 2), np.percentile(finite, 98)) if finite.size else (0.0, 1.0)
        for i, slope in enumerate(slopes):
            ax = axes[i, j]
            at = table["slope_deg"] == slope
            speeds, lengths, Z = _grid_image(table, solved & at, value)
            mesh = ax.pcolormesh(_edges(speeds), _edges(lengths), Z, cmap="viridis", vmin=lo, vmax=hi)
            failed = at & ~solved
            ax.plot(table["speed_kmh"][failed], table["step_length_m"][failed], "x", color="r", ms=5)
            if i == 0:
                ax.set_title(LABELS.get(name, (name,))[0], fontsize=10)
            if j == 0:
                ax.set_ylabel(f"slope {slope:+.1f} deg\nstep length (m)")
            if i == len(slopes) - 1:
                ax.set_xlabel("speed (km/h)")
        unit = LABELS.get(name, (name, ""))[1]
        fig.colorbar(mesh, ax=axes[:, j], location="bottom", shrink=0.9, aspect=25,
                     label=unit if unit and unit != "1" else LABELS.get(name, (name,))[0])
    fig.suptitle(title)
    save_figure(fig, path)


def _gaits_over_grid(path: Path, out: Path, table, solved, config) -> None:
    """Fig. 4.2-style stick figures over the grid: per slope (rows) and speed (columns) the
    solved gait nearest 0.7 m step length, drawn at four instants of its step."""
    slopes, speeds = np.unique(table["slope_deg"])[::-1], np.unique(table["speed_kmh"])
    fig, axes = subplots(len(slopes), len(speeds), figsize=(1.9 * len(speeds), 2.0 * len(slopes) + 0.6), squeeze=False)
    for i, slope in enumerate(slopes):
        for j, speed in enumerate(speeds):
            ax = axes[i, j]
            ax.set_aspect("equal")
            ax.axis("off")
            at = np.nonzero(solved & (table["slope_deg"] == slope) & (table["speed_kmh"] == speed))[0]
            if i == 0:
                ax.set_title(f"{speed:g} km/h", fontsize=9)
            if not at.size:
                ax.text(0.5, 0.5, "no solved gait", transform=ax.transAxes, ha="center", fontsize=7)
                continue
            k = at[np.argmin(np.abs(table["step_length_m"][at] - FIG42["step_length_m"]))]
            drawn = stored_states(out / "table.warm", table, k, config)
            if drawn is None:
                ax.text(0.5, 0.5, "optimum not stored", transform=ax.transAxes, ha="center", fontsize=7)
                continue
            model, states = drawn
            length = table["step_length_m"][k]
            for n, f in enumerate((0.0, 0.33, 0.66, 0.99)):
                draw_walker(ax, model, states[int(round(f * (len(states) - 1)))], origin=0.0,
                            slope=math.radians(slope), alpha=0.35 + 0.65 * n / 3, linewidth=1.0)
            draw_ground(ax, (-0.6, length + 0.6), math.radians(slope))
            ax.text(0.5, -0.02, f"{length:g} m", transform=ax.transAxes, ha="center", va="top", fontsize=7)
        axes[i, 0].text(-0.1, 0.5, f"{slope:+.1f} deg", transform=axes[i, 0].transAxes, rotation=90,
                        ha="right", va="center", fontsize=9)
    fig.suptitle("Kneed Walker optimal gaits over the grid (rows: slope; columns: speed; step length "
                 "nearest 0.7 m under each; four instants of one step, lighter = earlier)")
    fig.tight_layout()
    save_figure(fig, path)


def fig42(out: Path, table, solved, summary: dict, config) -> None:
    """The uphill, level and downhill gaits at 5 km/h, 0.7 m (or the nearest solved point)
    from the table's stored optima, re-simulated and drawn."""
    slopes = np.unique(table["slope_deg"])
    picks = [slopes.max(), 0.0 if 0.0 in slopes else slopes[len(slopes) // 2], slopes.min()]
    fig, axes = subplots(3, 1, figsize=(11, 10))
    findings = {}
    for ax, slope in zip(axes, picks):
        at = np.nonzero(solved & (table["slope_deg"] == slope))[0]
        gait = None
        if at.size:
            k = at[np.argmin(np.hypot(table["speed_kmh"][at] - FIG42["speed_kmh"],
                                      5 * (table["step_length_m"][at] - FIG42["step_length_m"])))]
            gait = stored_gait(out / "table.warm", table, k, config)
        if gait is None:
            ax.axis("off")
            ax.set_title(f"slope {slope:+.1f} deg: no solved gait with a stored optimum")
            findings[f"{slope:+.1f}"] = {"status": "missing"}
            continue
        model = gait.request.build_model()
        stem = f"gait_slope_{slope:+.1f}"
        write_gait(out / f"{stem}.h5", gait, model)
        plot_gait(out / f"{stem}.png", gait, model)
        draw_gait_strip(ax, gait, model)
        knee = math.degrees(gait.states[-1, 3] - gait.states[-1, 4])
        lean = -math.degrees(float(np.mean(gait.states[:, 0]))) - float(slope)
        ax.set_title(f"slope {slope:+.1f} deg, {gait.request.speed_kmh:g} km/h, {gait.request.step_length:g} m "
                     f"({gait.status}): knee bend at contact {knee:.1f} deg, torso lean {lean:+.1f} deg "
                     f"forward, cost {gait.solution.cost:.4f}")
        findings[f"{slope:+.1f}"] = {"status": gait.status, "speed_kmh": gait.request.speed_kmh,
                                     "step_length_m": gait.request.step_length, "knee_at_contact_deg": knee,
                                     "torso_lean_forward_deg": lean, "cost": gait.solution.cost,
                                     "controls": gait.controls, "max_floquet": float(np.max(np.abs(gait.floquet)))
                                     if gait.floquet.size else None}
    fig.suptitle("Kneed Walker optimal gaits (thesis Fig. 4.2): uphill, level, downhill")
    fig.tight_layout()
    save_figure(fig, out / "fig4_2_gaits.png")
    summary["fig4_2"] = findings


def _setting(value) -> str:
    """A settings cell as written (read_table turned numbers into floats)."""
    if isinstance(value, (float, np.floating)):
        return str(int(value)) if float(value).is_integer() else repr(float(value))
    return str(value)


def _runs(out: Path) -> list[dict]:
    path = out / "runs.csv"
    if not path.exists():
        return []
    lines = [line for line in path.read_text().splitlines(keepends=True) if line.endswith("\n")]
    return [dict(r) for r in csv.DictReader(lines)]      # a line cut by a kill mid-append is left out


def point_time_distribution(seconds: np.ndarray, solved: np.ndarray) -> dict:
    """Per-point wall time (s, the worker's, each point's whole search) of all, solved and
    failed points: count, sum, mean and the 10/25/50/75/90/100 % quantiles."""
    out = {}
    for name, mask in (("all", np.ones_like(solved, dtype=bool)), ("solved", solved), ("failed", ~solved)):
        values = np.asarray(seconds, dtype=float)[mask]
        values = values[np.isfinite(values)]
        out[name] = {"count": int(values.size), "sum": float(values.sum()),
                     **({"mean": float(values.mean()),
                         **{f"q{q}": float(np.quantile(values, q / 100)) for q in (10, 25, 50, 75, 90, 100)}}
                        if values.size else {})}
    return out


def unreached_points(walker: WalkerTask, table) -> dict:
    """The points of the walker's default grid without a row (issue 16 item 2: evidence
    for every unsolved point): per point its grid neighbours' states; with no solved
    neighbour the table's continuation cannot start it at all."""
    axes = tuple((n, tuple(np.round(np.linspace(*walker.table_axes[n]), 10))) for n in AXES)
    grid = Grid(axes)
    status = {}
    for k in range(len(table["status"])):
        try:
            status[grid.index({n: float(table[n][k]) for n in AXES})] = str(table["status"][k])
        except ValueError:
            continue                                    # a row off the default grid
    points = []
    for idx in grid.indices():
        if idx in status:
            continue
        around = [status.get(nb) for nb in grid.neighbours(idx)]
        solved = sum(s == "solved" for s in around)
        points.append({**grid.point(idx), "solved_neighbours": solved,
                       "failed_neighbours": sum(s is not None and s != "solved" for s in around),
                       "unreached_neighbours": sum(s is None for s in around),
                       "why": "no solved grid neighbour: the continuation cannot start it" if not solved
                       else "has a solved neighbour: the run ended before it was picked"})
    return {"count": len(points), "without_solved_neighbour": sum(not p["solved_neighbours"] for p in points),
            "points": points}


def write_report(out: Path, walker: WalkerTask, columns: Sequence[str] | None = None) -> dict:
    """Write table.tex, the figures and summary.json for the table in ``out`` from its
    table.csv and stored optima (no NLP is solved; the Fig. 4.2 gaits are re-simulated).
    ``columns`` chooses the LaTeX table's columns (default: the walker's)."""
    table = read_table(out / "table.csv")
    missing = [c for c in control_fields(walker) + ("status", "speed_kmh", "step_length_m", "slope_deg") if c not in table]
    if missing:
        raise ValueError(f"not a {walker.name} gait table (no columns {missing})")
    solved = table["status"] == "solved"
    runs = _runs(out)
    summary = {"points": int(len(solved)), "solved": int(solved.sum()), "failed": int((~solved).sum()),
               "settings": {c: sorted({_setting(v) for v in table[c]}) for c in SETTING_COLUMNS if c in table},
               "command_wall_time_s": [float(r["wall_time_s"]) for r in runs],
               "commands": runs,
               "total_command_wall_time_s": float(sum(float(r["wall_time_s"]) for r in runs)),
               "sum_point_seconds": float(np.nansum(table["seconds"])),
               "median_point_seconds": float(np.nanmedian(table["seconds"])),
               "point_seconds": point_time_distribution(table["seconds"], solved),
               "median_iterations": float(np.nanmedian(table["iterations"])),
               "median_solve_s": float(np.nanmedian(table["solve_s"])),
               "max_resim_error_solved": float(np.max(table["resim_error"][solved])) if solved.any() else None,
               "stable_fraction_of_solved": float(np.mean(table["stable"][solved] > 0)) if solved.any() else None,
               "unreached": unreached_points(walker, table)}
    write_latex(out / "table.tex", table, walker, columns, name=Path(out).resolve().name)
    if solved.sum() >= 4:
        walker_figures(walker, out, table, solved, summary)
    with atomic_path(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=2, default=float) + "\n")
    return summary
