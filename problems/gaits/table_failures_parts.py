"""One attempt's part of an unsolved gait-table row's evidence: its method and what it gave
(the classes of ``problems.gaits.table_failures``' docstring), shared by the failure report
and the per-row starts (``problems.gaits.table_starts``)."""

from __future__ import annotations

import re

SEQUENCES = ("strike-release", "bent-contact")
_ERROR = re.compile(r"transcription (?:re-simulates with error|error) ([0-9.eE+-]+)")
_STATUS = re.compile(r"IPOPT (\w+)")
BOUND = re.compile(r"(\w+)=[-+0-9.e]+ \((lower|upper)\)")
_CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
_NOT_TRIED = re.compile(r"\s*(?:earlier attempt: )?[\w-]+ not tried")
"""A part that is itself an attempt not made ('bent-contact not tried: ...'); a ladder's part that
ends '...; bent-contact not tried: the strike-release ladder converged' is the ladder's outcome."""


def method_of(part: str) -> str | None:
    """The method of one evidence part: 'first pass SEQ', 'ladder SEQ', 'touch SEQ', or
    None for a note (a stage's pick, a budget note) that is no attempt."""
    words = part.replace("earlier attempt: ", "").replace("then bent-contact, converted from it at", "").split()
    sequence = next((w.rstrip(",:") for w in words[:8] if w.rstrip(",:") in SEQUENCES), None)
    if sequence is None:
        return None
    if f"{sequence} ladder from" in part or f"{sequence} ladder rung" in part:
        return f"ladder {sequence}"
    if "touch" in part and "retry" in part:
        return f"touch {sequence}"
    return f"first pass {sequence}"


def outcome(part: str) -> tuple[str, float | None]:
    """(class, transcription error or None) of one attempt part (the classes of
    ``table_failures``' docstring)."""
    if _NOT_TRIED.match(part):
        return "not tried", None
    if "stopped after" in part and "ladder" in part and "judged on" not in part:
        return "ladder stopped", None
    errors = [float(e) for e in _ERROR.findall(part)]
    statuses = _STATUS.findall(part)
    final = statuses[-1] if statuses else ""
    if final in _CONVERGED and errors:
        return ("another orbit" if errors[-1] >= 1 else "near"), errors[-1]
    if final in _CONVERGED:
        return "converged, no verdict (hard limit)", None
    if final:
        return f"not converged ({final})", None
    return "hard limit", None
