"""Which starts an unsolved gait-table row was tried from and how far each got, and the
physical reason gaits-nlp measured for it (issue 16 item 2's per-row evidence, for
``problems.gaits.table_failures``).

A row's evidence (``table.csv``) holds its attempts, the latest first and earlier ones after
' || '; each attempt is one stage's try: the first pass (``SEQ warm from (P) ...``, a
start P and what each knee sequence gave) or a ladder (``SEQ ladder from (P) in N rungs:
(rung) IPOPT status, ...``, the source P in its note ``ladder retry stage from (P)``). For a
ladder the report gives the part of the way from P to the row's point that its furthest
converged rung covered: the rung's projection on the straight line P -> point, in rung
units (``table_ladder.RUNGS``: 0.25 km/h, 0.05 m, 0.54 deg), 0 at P and 100 % at the point;
'none' when no rung converged. The physical reason is gaits-nlp's relaxed-damper chain at
the point (``bench.gaits_chain``'s table in ``results/bench/gaits_chain.md``, read by
``table_edge.damper_lines``): a relaxed exact orbit with a negative damper coefficient walks
only with that damper adding energy (J/kg per step); a relaxed chain that does not reach an
exact orbit says the point does not walk even with the dampers relaxed; for those, gaits-nlp's
``bench.gaits_chain_why`` gives the reason in one line per row (its '## Per row' table).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path

from problems.gaits.table_edge import damper_lines
from problems.gaits.table_failures_parts import method_of, outcome

Point = tuple[float, float, float]
"""(km/h, m, deg)."""
SCALE = (0.25, 0.05, 0.54)
"""Rung units (km/h, m, deg) of the part of the way (``table_ladder.RUNGS``)."""
_NUM = r"([-+0-9.eE]+)"
_FULL = rf"\({_NUM} km/h, {_NUM} m, {_NUM} deg\)"
_LADDER = re.compile(rf"(strike-release|bent-contact) ladder from {_FULL}")
_RUNG = re.compile(rf"{_FULL} IPOPT (\w+)")
_WARM = re.compile(rf"^(?:earlier attempt: )?(strike-release|bent-contact) warm from (?:the strike-release iterate, "
                   rf"converted, of )?{_FULL}")
_SOURCE = re.compile(rf"ladder retry stage from \({_NUM}, {_NUM}, {_NUM}\)")
_CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
SHORT = {"strike-release": "SR", "bent-contact": "BC"}


def _point(groups: Sequence[str]) -> Point:
    return tuple(float(v) for v in groups)  # type: ignore[return-value]


def _fmt(p: Point) -> str:
    return "/".join(f"{v:g}" for v in p)


def fraction(start: Point, goal: Point, at: Point) -> float:
    """Part of the way from ``start`` to ``goal`` that ``at`` covers (its projection on the
    line, in rung units ``SCALE``; 0 at ``start``, 1 at ``goal``)."""
    d = [(g - s) / k for s, g, k in zip(start, goal, SCALE)]
    a = [(x - s) / k for s, x, k in zip(start, at, SCALE)]
    norm = sum(v * v for v in d)
    return sum(u * v for u, v in zip(a, d)) / norm if norm > 0 else 1.0


def attempts(row: Mapping[str, str]) -> list[str]:
    """One line per attempt of an unsolved row, the latest first: its stage (first pass,
    touch retry, ladder) and start and, per knee sequence (SR strike-release, BC
    bent-contact), what it gave; a ladder also how far its furthest converged rung got."""
    goal = _point([row["speed_kmh"], row["step_length_m"], row["slope_deg"]])
    lines = []
    for chunk in row.get("evidence", "").split(" || "):
        parts = chunk.split(" | ")
        source = next((_point(m.groups()) for p in parts for m in [_SOURCE.search(p)] if m), None)
        ladders = [p for p in parts if _LADDER.search(p)]
        if ladders:
            start = source or _point(_LADDER.search(ladders[0]).groups()[1:])
            best = max((fraction(start, goal, _point(m.groups()[:3])) for p in ladders for m in _RUNG.finditer(p)
                        if m.group(4) in _CONVERGED), default=None)
            gave = ", ".join(f"{SHORT[_LADDER.search(p).group(1)]} {_gave(p)}" for p in ladders)
            way = f"{100 * best:.0f} %" if best is not None else "none"
            lines.append(f"ladder from {_fmt(start)} (converged {way} of the way): {gave}")
            continue
        warm = [(m, p) for p in parts for m in [_WARM.search(p)] if m]
        if warm:
            start = _point(warm[0][0].groups()[1:])
            gave = ", ".join(f"{SHORT[m.group(1)]} {_gave(p)}" for m, p in warm)
            stage = "touch" if any((method_of(p) or "").startswith("touch") for _, p in warm) else "first pass"
            lines.append(f"{stage} from {_fmt(start)}: {gave}")
    return lines


def _gave(part: str) -> str:
    """What one sequence's part gave, short: its class, the final IPOPT status of a stopped
    ladder, the transcription error of a converged one."""
    kind, error = outcome(part)
    if kind == "ladder stopped":
        statuses = _RUNG.findall(part)
        return f"stopped ({statuses[-1][3]})" if statuses else "stopped"
    return f"{kind} {error:.2g}" if error is not None else kind


def why_lines(path: Path) -> dict[Point, str]:
    """Point -> gaits-nlp's one-line physical reason from the '## Per row' table of
    ``bench.gaits_chain_why``'s report (``| km/h, m, deg | reason |``); {} without it."""
    if not Path(path).is_file():
        return {}
    found, inside = {}, False
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            inside = line.strip() == "## Per row"
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not inside or len(cells) < 2:
            continue
        try:
            found[_point(cells[0].split(","))] = cells[1]
        except ValueError:
            continue
    return found


def reasons(path: Path, rows: Sequence[Mapping[str, str]], why: Path | None = None) -> dict[Point, str]:
    """Point -> the physical reason from gaits-nlp's relaxed-damper table at ``path`` (module
    docstring), for the unsolved rows it has, with ``why``'s one-line reason
    (``why_lines``) after it where it has one."""
    found = {}
    for line in damper_lines(path, rows)[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        point = _point(cells[0].split(","))
        verdict, coefficients, energy = cells[2], cells[3], cells[4]
        try:
            values = [float(v) for v in coefficients.split(",")]
        except ValueError:
            continue
        negative = [f"{n} = {v:g}" for n, v in zip(("dK1", "dTo"), values) if v < 0]
        if verdict.startswith("solved") and negative:
            found[point] = (f"walks relaxed only with {' and '.join(negative)} < 0, an active damper (stance-knee, "
                            f"torso, swing-knee damper {energy} J/kg per step)")
        elif verdict.startswith("solved"):
            found[point] = f"walks relaxed with passive dampers ({verdict})"
        else:
            found[point] = f"does not walk even with the dampers relaxed: {verdict.removeprefix('failed, ')}"
    for point, reason in (why_lines(why) if why is not None else {}).items():
        if point in found:
            found[point] += f"; {reason}"
    return found
