"""``table.tex`` of a gait table, ready to ``\\input`` (needs ``\\usepackage{booktabs,longtable}``).

Two longtables: the solved points sorted by slope, speed and step length (a rule between
slopes), with a caption naming the gates and the settings, a label (``tab:gaits-NAME``,
NAME the table's directory), Greek symbols and units in the headers and a fixed number of
decimals per column (so a stiffness of 6.4e-08 prints as 0.000, not beside 0.0686 in
another notation); then the failed points with their reasons (``tab:gaits-NAME-failed``).
Columns are chosen by name (:data:`LATEX_COLUMNS` and ``control_NAME``).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from types import MappingProxyType
from typing import Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.gaits.walkers import WalkerTask

LATEX_COLUMNS = MappingProxyType({
    "speed_kmh": (r"$v$ (km/h)", "{:.1f}"),
    "step_length_m": (r"$\ell$ (m)", "{:.2f}"),
    "slope_deg": (r"$\gamma$ ($^\circ$)", "{:+.2f}"),
    "knee_sequence": ("knees", "text"),
    "cost": (r"$E$", "{:.4f}"),
    "period_s": (r"$T$ (s)", "{:.3f}"),
    "resim_error": (r"$\max|\Delta x|$", "sci"),
    "transcription_error": (r"$\max|\Delta x_\mathrm{tr}|$", "sci"),
    "max_floquet": (r"$\max|\lambda|$", "sig"),
    "knee_at_contact_deg": (r"knee ($^\circ$)", "{:.1f}"),
    "torso_lean_deg": (r"lean ($^\circ$)", "{:+.1f}"),
    "iterations": ("iter.", "{:.0f}"),
    "seconds": ("time (s)", "{:.1f}"),
})
"""Column name -> (LaTeX header with units, format: a str.format pattern, 'sci' (a x 10^b),
'sig' (3 significant digits, a x 10^b outside 1e-3..1e4) or 'text' (escaped))."""

_STIFFNESS, _DAMPING, _ANGLE, _IMPULSE = r"N\,m/rad/kg", r"N\,m\,s/rad/kg", "rad", r"N\,s/kg"
CONTROL_HEADERS = MappingProxyType({
    "kappa": (r"\kappa", _STIFFNESS, "{:.3f}"), "iota": (r"\iota", _IMPULSE, "{:.4f}"),
    "kK1": (r"\kappa_{K1}", _STIFFNESS, "{:.3f}"), "dK1": (r"d_{K1}", _DAMPING, "{:.3f}"),
    "kK2": (r"\kappa_{K2}", _STIFFNESS, "{:.3f}"), "dK2": (r"d_{K2}", _DAMPING, "{:.3f}"),
    "phi0K2": (r"\phi^0_{K2}", _ANGLE, "{:.3f}"), "kH": (r"\kappa_H", _STIFFNESS, "{:.3f}"),
    "kTo": (r"\kappa_{To}", _STIFFNESS, "{:.3f}"), "phi0To": (r"\phi^0_{To}", _ANGLE, "{:.3f}"),
    "dTo": (r"d_{To}", _DAMPING, "{:.3f}"),
})
"""Control -> (symbol, unit (per kg body mass), format); the header stacks the unit under
the symbol (``\\shortstack``, LaTeX kernel)."""

DEFAULT_COLUMNS = MappingProxyType({
    "kneed": ("speed_kmh", "step_length_m", "slope_deg", "knee_sequence", "control_kK1", "control_kK2",
              "control_kH", "control_kTo", "control_phi0To", "control_iota", "cost", "max_floquet"),
    "anthropomorphic": ("speed_kmh", "step_length_m", "control_kappa", "control_iota", "period_s",
                        "max_floquet", "resim_error"),
})
MODEL_TITLES = MappingProxyType({"kneed": "Kneed Walker", "anthropomorphic": "Anthropomorphic Walker"})
_ESCAPES = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
            "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
            "<": r"\textless{}", ">": r"\textgreater{}", "|": r"\textbar{}"}


def escape(text: str) -> str:
    """Plain text -> LaTeX text (special characters escaped)."""
    return "".join(_ESCAPES.get(ch, ch) for ch in str(text))


def header_and_format(column: str) -> tuple[str, str]:
    if column.startswith("control_"):
        name = column.removeprefix("control_")
        symbol, unit, fmt = CONTROL_HEADERS.get(name, (escape(name), "", "{:.3f}"))
        return (f"\\shortstack{{${symbol}$\\\\ \\scriptsize {unit}}}" if unit else f"${symbol}$"), fmt
    return LATEX_COLUMNS[column]


def cell(value, fmt: str) -> str:
    """One formatted cell; missing numbers are an en dash."""
    if fmt == "text":
        return escape(value)
    if not np.isfinite(value):
        return "--"
    if fmt in ("sci", "sig") and not (fmt == "sig" and 1e-3 <= abs(value) < 1e4):
        if value == 0:
            return "$0$"
        exponent = int(math.floor(math.log10(abs(value))))
        mantissa = value / 10 ** exponent
        return f"${mantissa:.1f}\\times10^{{{exponent}}}$"
    text = f"{value:#.3g}".rstrip(".") if fmt == "sig" else fmt.format(value)
    return "$-$" + text[1:] if text.startswith("-") else text


def _sorted_rows(table, mask) -> list[int]:
    keys = [table[a] for a in ("step_length_m", "speed_kmh", "slope_deg") if a in table]
    order = np.lexsort(keys)
    return [int(k) for k in order if mask[k]]


def _settings_text(table) -> str:
    parts = []
    for name, label in (("method", "{}"), ("intervals", "{} intervals"), ("knee_sequence_setting", "knee sequence {}"),
                        ("package_version", "physmotion {}"), ("gait_code", "gait code {}")):
        if name in table:
            values = sorted({str(v) for v in table[name]})
            values = [v.removesuffix(".0") for v in values if v not in ("none", "nan")]
            if values:
                parts.append(label.format("/".join(values)))
    return escape(", ".join(parts))


def latex_table(table, walker: WalkerTask, columns: Sequence[str] | None = None, name: str | None = None) -> str:
    """The text of table.tex (see the module docstring); labels ``tab:gaits-NAME`` and
    ``tab:gaits-NAME-failed`` (``name``: default the walker's; the report passes the
    table's directory name, so that e.g. kneed and kneed_free can be \\input together)."""
    model = walker.name
    label = "tab:gaits-" + re.sub(r"[^A-Za-z0-9_.-]", "-", name or model)
    columns = [c for c in (columns or DEFAULT_COLUMNS[model]) if c in table]
    solved = table["status"] == "solved"
    title = MODEL_TITLES.get(model, model)
    gates = (r"IPOPT converged, re-simulation error $\le 10^{-4}$, speed and step length within "
             r"$10^{-3}$ relative")
    units = ("controls per kg body mass; $E$ the cost (4.9); "
             "$\\max|\\lambda|$ the largest Floquet multiplier (stable below 1)")
    settings = _settings_text(table)
    caption = (f"{title} optimal gaits: {int(solved.sum())} of {len(solved)} computed points solved ({gates})"
               + (f"; {settings}" if settings else "") + f". {units}.")
    if (~solved).any():
        caption += f" Failed points: Table~\\ref{{{label}-failed}}."
    specs = ["l" if header_and_format(c)[1] == "text" else "r" for c in columns]
    heads = " & ".join(header_and_format(c)[0] for c in columns) + r" \\"
    lines = [f"% {title} gait table; \\input needs \\usepackage{{booktabs,longtable}}",
             r"\begingroup\small", r"\begin{longtable}{" + "".join(specs) + "}",
             f"\\caption{{{caption}}}\\label{{{label}}}\\\\", r"\toprule", heads, r"\midrule",
             r"\endfirsthead", r"\toprule", heads, r"\midrule", r"\endhead", r"\bottomrule", r"\endlastfoot"]
    previous = None
    for k in _sorted_rows(table, solved):
        slope = table["slope_deg"][k] if "slope_deg" in table else None
        if previous is not None and slope != previous:
            lines.append(r"\midrule")
        previous = slope
        lines.append(" & ".join(cell(table[c][k], header_and_format(c)[1]) for c in columns) + r" \\")
    lines += [r"\end{longtable}"]
    failed = _sorted_rows(table, ~solved)
    if failed:
        axes = [a for a in ("speed_kmh", "step_length_m", "slope_deg") if a in table and
                (a != "slope_deg" or walker.slope_axis)]
        head = " & ".join(LATEX_COLUMNS[a][0] for a in axes) + r" & reason \\"
        lines += [r"\begin{longtable}{" + "r" * len(axes) + r"p{0.62\linewidth}}",
                  f"\\caption{{{title} grid points without a gait ({len(failed)} of {len(solved)}) and why}}"
                  f"\\label{{{label}-failed}}\\\\",
                  r"\toprule", head, r"\midrule", r"\endfirsthead", r"\toprule", head, r"\midrule", r"\endhead",
                  r"\bottomrule", r"\endlastfoot"]
        for k in failed:
            reason = str(table["reason"][k]) if "reason" in table else ""
            status = str(table["status"][k])
            text = reason if reason and reason != "nan" else status
            lines.append(" & ".join(cell(table[a][k], LATEX_COLUMNS[a][1]) for a in axes)
                         + f" & {escape(text)} \\\\")
        lines += [r"\end{longtable}"]
    lines.append(r"\endgroup")
    return "\n".join(lines) + "\n"


def write_latex(path: Path, table, walker: WalkerTask, columns: Sequence[str] | None = None,
                name: str | None = None) -> None:
    """Write :func:`latex_table` to ``path`` atomically."""
    text = latex_table(table, walker, columns, name)
    with atomic_path(path) as tmp:
        tmp.write_text(text)
