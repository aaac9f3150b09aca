"""The report of a gait table: LaTeX table, thesis-style figures, fits and findings.

Anthropomorphic Walker: Fig. 3.3 (kappa and iota over speed and step length) and Fig. 3.4
(iota against the pre-collision leg velocities with the least-squares bilinear fit
iota ~ c0 + c1 v1 + c2 v2 + c3 v1 v2 and its R^2, the mean of the tracker's prior).
Kneed Walker: the spring parameters against slope, and the three Fig. 4.2 gaits (uphill,
level, downhill) re-solved and drawn. ``summary.json`` holds the counts and findings.
"""

from __future__ import annotations

import csv
import functools
import json
import math
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ocp.grid import Grid
from ocp.sweep_store import SweepStore
from problems.common.atomic import atomic_path
from problems.common.figures import figure, save_figure, subplots
from problems.gaits.gait_file import write_gait
from problems.gaits.plots import draw_gait_strip, plot_gait
from problems.gaits.table_points import TableConfig, search_point, table_fields
from problems.gaits.walkers import AnthropomorphicTask, KneedTask, WalkerTask

FIG42 = MappingProxyType({"speed_kmh": 5.0, "step_length_m": 0.7})


def read_table(path: Path) -> dict[str, np.ndarray]:
    """The table CSV as columns; numbers as floats (NaN where empty), text as str arrays."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    columns = {}
    for name in rows[0] if rows else []:
        values = [r[name] for r in rows]
        try:
            columns[name] = np.array([_number(v) for v in values])
        except ValueError:
            columns[name] = np.array(values)
    return columns


def _number(text: str) -> float:
    if text in ("", "None"):
        return math.nan
    if text in ("True", "False"):
        return float(text == "True")
    return float(text)


def write_latex(path: Path, table: dict[str, np.ndarray], walker: WalkerTask) -> None:
    """The table as a LaTeX longtable (``\\input``-able; needs the longtable package)."""
    controls = [c for c in table if c.startswith("control_")]
    columns = ["speed_kmh", "step_length_m"] + (["slope_deg"] if walker.slope_axis else []) + controls + [
        "cost", "period_s", "resim_error", "max_floquet"]
    heads = {"speed_kmh": "$v$ (km/h)", "step_length_m": "$l$ (m)", "slope_deg": r"$\gamma$ ($^\circ$)",
             "cost": "$E$", "period_s": "$T$ (s)", "resim_error": "resim err.", "max_floquet": r"$\max|\lambda|$"}
    names = [heads.get(c, "$" + c.removeprefix("control_").replace("phi0", r"\phi^0_{").replace("K2", "K2}")
                       .replace("To", "To}") + "$" if c.startswith("control_phi0") else
                       "$" + c.removeprefix("control_") + "$") for c in columns]
    lines = [r"\begin{longtable}{" + "r" * len(columns) + "l}", " & ".join(names) + r" & status \\ \hline\endhead"]
    for k in range(len(table["status"])):
        cells = []
        for c in columns:
            v = table[c][k]
            cells.append("--" if not np.isfinite(v) else (f"{v:.3g}" if c in ("resim_error",) else f"{v:.4g}"))
        lines.append(" & ".join(cells) + f" & {table['status'][k]} \\\\")
    lines.append(r"\end{longtable}")
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")


def bilinear_fit(v1: np.ndarray, v2: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    """Least squares y ~ c0 + c1 v1 + c2 v2 + c3 v1 v2; returns (c, R^2)."""
    basis = np.column_stack([np.ones_like(v1), v1, v2, v1 * v2])
    c, *_ = np.linalg.lstsq(basis, y, rcond=None)
    residual = y - basis @ c
    r2 = 1.0 - float(residual @ residual) / float(((y - y.mean()) ** 2).sum())
    return c, r2


def _grid_image(table, solved, value):
    speeds = np.unique(table["speed_kmh"])
    lengths = np.unique(table["step_length_m"])
    Z = np.full((len(lengths), len(speeds)), np.nan)
    for k in np.nonzero(solved)[0]:
        Z[np.searchsorted(lengths, table["step_length_m"][k]), np.searchsorted(speeds, table["speed_kmh"][k])] = value[k]
    return speeds, lengths, Z


@functools.singledispatch
def walker_figures(walker: WalkerTask, out: Path, table, solved, summary: dict, config: TableConfig,
                   figure_gaits: bool = True) -> None:
    """The walker's figures and findings (into ``summary``), chosen by the task object's type."""
    raise NotImplementedError(f"no report figures for {type(walker).__name__}")


@walker_figures.register
def aw_report(walker: AnthropomorphicTask, out: Path, table, solved, summary: dict, config: TableConfig,
              figure_gaits: bool = True) -> None:
    """Fig. 3.3 (kappa, iota over speed and step length) and Fig. 3.4 (bilinear fit of iota)."""
    fig, axes = subplots(1, 2, figsize=(11, 4.5))
    for ax, name, label in zip(axes, ("control_kappa", "control_iota"), ("stiffness kappa", "impulse iota")):
        speeds, lengths, Z = _grid_image(table, solved, table[name])
        cs = ax.contourf(speeds, lengths, Z, levels=15, cmap="viridis")
        ax.contour(speeds, lengths, Z, levels=15, colors="k", linewidths=0.4)
        fig.colorbar(cs, ax=ax)
        failed = ~solved
        ax.plot(table["speed_kmh"][failed], table["step_length_m"][failed], "rx", ms=5, label="failed")
        ax.set(xlabel="speed (km/h)", ylabel="step length (m)", title=f"optimal {label} (Fig. 3.3)")
        if failed.any():
            ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, out / "fig3_3_controls.png")

    v1, v2, iota = table["pre_impact_dphi_stance"][solved], table["pre_impact_dphi_swing"][solved], table["control_iota"][solved]
    c, r2 = bilinear_fit(v1, v2, iota)
    summary["iota_bilinear_fit"] = {"coefficients_c0_c1_c2_c3": c.tolist(), "r2": r2,
                                    "model": "iota = c0 + c1*dphi1_minus + c2*dphi2_minus + c3*dphi1_minus*dphi2_minus"}
    fig = figure(figsize=(7, 5.5))
    ax = fig.add_subplot(projection="3d")
    ax.scatter(v1, v2, iota, c=iota, cmap="viridis", s=14)
    g1, g2 = np.meshgrid(np.linspace(v1.min(), v1.max(), 20), np.linspace(v2.min(), v2.max(), 20))
    ax.plot_wireframe(g1, g2, c[0] + c[1] * g1 + c[2] * g2 + c[3] * g1 * g2, color="0.4", lw=0.5)
    ax.set(xlabel="dphi1- (rad/s)", ylabel="dphi2- (rad/s)", zlabel="iota",
           title=f"impulse vs pre-collision velocities (Fig. 3.4)\nbilinear fit R^2 = {r2:.4f}")
    save_figure(fig, out / "fig3_4_impulse_fit.png")


@walker_figures.register
def kw_report(walker: KneedTask, out: Path, table, solved, summary: dict, config: TableConfig,
              figure_gaits: bool = True) -> None:
    """Controls, knee at contact and torso lean against slope; the three Fig. 4.2 gaits."""
    controls = [c for c in table if c.startswith("control_")]
    slopes = np.unique(table["slope_deg"])
    extra = ["knee_at_contact_deg", "torso_lean_deg"]
    fig, axes = subplots(3, 4, figsize=(14, 9))
    stats = {}
    for ax, name in zip(axes.ravel(), controls + extra):
        med, lo, hi = [], [], []
        for s in slopes:
            v = table[name][solved & (table["slope_deg"] == s)]
            med.append(np.median(v) if v.size else np.nan)
            lo.append(np.percentile(v, 25) if v.size else np.nan)
            hi.append(np.percentile(v, 75) if v.size else np.nan)
        ax.fill_between(slopes, lo, hi, alpha=0.3)
        ax.plot(slopes, med, "o-")
        ax.set(title=name.removeprefix("control_"), xlabel="slope (deg)")
        stats[name] = {f"{s:g}": m for s, m in zip(slopes, med)}
    for ax in axes.ravel()[len(controls) + len(extra):]:
        ax.axis("off")
    fig.suptitle("Kneed Walker: optimal parameters against slope (median and interquartile range over speed and step length)")
    fig.tight_layout()
    save_figure(fig, out / "kw_params_vs_slope.png")
    summary["median_by_slope"] = stats
    kK2 = table["control_kK2"][solved]
    summary["swing_knee_stiffness_range"] = [float(kK2.min()), float(kK2.max())] if kK2.size else None
    if figure_gaits:
        fig42(out, table, solved, summary, config)


def fig42(out: Path, table, solved, summary: dict, config) -> None:
    """Re-solve the uphill, level and downhill gaits at 5 km/h, 0.7 m and draw them."""
    slopes = np.unique(table["slope_deg"])
    picks = [slopes.max(), 0.0 if 0.0 in slopes else slopes[len(slopes) // 2], slopes.min()]
    fig, axes = subplots(3, 1, figsize=(11, 9))
    findings = {}
    for ax, slope in zip(axes, picks):
        point = {"speed_kmh": FIG42["speed_kmh"], "step_length_m": FIG42["step_length_m"], "slope_deg": float(slope)}
        gait, _ = search_point(config, point, _table_payload(out, table, slope, config.walker))
        request = gait.request
        model = request.build_model()
        stem = f"gait_slope_{slope:+.1f}"
        write_gait(out / f"{stem}.h5", gait, model)
        plot_gait(out / f"{stem}.png", gait, model)
        draw_gait_strip(ax, gait, model, steps=3)
        knee = math.degrees(gait.states[-1, 3] - gait.states[-1, 4])
        lean = -math.degrees(float(np.mean(gait.states[:, 0]))) - float(slope)
        ax.set_title(f"slope {slope:+.1f} deg: {gait.status}, knee at contact {knee:.1f} deg, "
                     f"torso lean {lean:+.1f} deg forward, cost {gait.solution.cost:.4f}")
        findings[f"{slope:+.1f}"] = {"status": gait.status, "knee_at_contact_deg": knee,
                                     "torso_lean_forward_deg": lean, "cost": gait.solution.cost,
                                     "controls": gait.controls, "max_floquet": float(np.max(np.abs(gait.floquet)))
                                     if gait.floquet.size else None}
    fig.suptitle("Kneed Walker optimal gaits at 5 km/h, 0.7 m (Fig. 4.2): uphill, level, downhill")
    fig.tight_layout()
    save_figure(fig, out / "fig4_2_gaits.png")
    summary["fig4_2"] = findings


def _table_payload(out: Path, table, slope, walker: WalkerTask) -> np.ndarray | None:
    """The stored iterate of the table point at (5 km/h, 0.7 m, slope), if it was solved."""
    speeds, lengths, slopes = (tuple(np.unique(table[k])) for k in ("speed_kmh", "step_length_m", "slope_deg"))
    grid = Grid((("speed_kmh", speeds), ("step_length_m", lengths), ("slope_deg", slopes)))
    store = SweepStore(out / "table.csv", grid, table_fields(walker))
    point = {"speed_kmh": FIG42["speed_kmh"], "step_length_m": FIG42["step_length_m"], "slope_deg": slope}
    try:
        payload = store.payload(grid.index(point))
    except ValueError:
        return None
    return payload


def write_report(out: Path, walker: WalkerTask, config: TableConfig, figure_gaits: bool = True) -> dict:
    """Write table.tex, the figures and summary.json for the table in ``out``;
    ``figure_gaits`` False skips re-solving the three Fig. 4.2 gaits (KW)."""
    table = read_table(out / "table.csv")
    solved = table["status"] == "solved"
    summary = {"points": int(len(solved)), "solved": int(solved.sum()), "failed": int((~solved).sum()),
               "median_iterations": float(np.median(table["iterations"])),
               "median_solve_s": float(np.median(table["solve_s"])),
               "max_resim_error_solved": float(np.max(table["resim_error"][solved])) if solved.any() else None,
               "stable_fraction_of_solved": float(np.mean(table["stable"][solved] > 0)) if solved.any() else None}
    write_latex(out / "table.tex", table, walker)
    if solved.sum() >= 4:
        walker_figures(walker, out, table, solved, summary, config, figure_gaits)
    with atomic_path(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=2, default=float) + "\n")
    return summary
