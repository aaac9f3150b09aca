"""Where the ladder retry stage's time goes, and which early-stop rules would have saved
it without losing a solved point, read from the committed KW table alone (issue 16
items 2 and 3): ``python -m bench.gaits_failures_rules [--table CSV] [--out MD]``.

Every ladder a committed row records (``problems.gaits.table_ladder``: the row's latest
attempt and every earlier one after ' || ') is parsed from its evidence: per IPOPT solve
the rung (km/h, m, deg), the IPOPT status, iterations and wall seconds (the worker's,
under the run's load), and how the ladder ended (solved at the point, converged at the
point but judged failed, or stopped after a rung failed even halved). Each rule is then
replayed on those solves, side by side with the committed run:

* ``no identical repeat``: a rung that failed is not solved again from the same start at
  the same point. A failed rung is halved towards the last converged point; when that
  point *is* the rung (a converted bent-contact optimum solved at its own point, one rung),
  the "halved" rung is the same NLP from the same iterate: IPOPT repeats the same solve
  (the bench checks that every such repeat ended with the same status and iterations).
  Lossless by construction.
* ``at most H halvings``: the ladder ends at the (H+1)-th failed rung.
* ``rung cap K iterations``: a solve that needed more than K iterations would not have
  converged; a solved ladder with such a converged rung counts as lost (conservative: a
  halving might have recovered it) and every solve's seconds are scaled by
  min(its, K) / its (a ladder that stops earlier saves more: not counted).
* ``no bent-contact continuation``: the strike-release ladder's end is the row's end.
* ``continuation rule``: the bent-contact continuation is skipped where
  ``problems.gaits.table_rules.skip_continuation`` says (the ladder stage's default: the
  strike-release ladder converged at the point, or the point is uphill).
* ``stage's rules``: ``no identical repeat`` and the continuation rule; ``+ CPU cap``:
  every solve's seconds at most ``table_ladder.RUNG_MAX_CPU_S`` (the rung's CPU cap,
  eadba9d; earlier ladders ran uncapped; CPU seconds, so on a loaded machine a capped
  rung's wall is longer: a lower bound); ``+ final-status rule``
  (``table_rules.stop_halving``): in a ladder no continuation follows (a continuation, or
  uphill), a rung that ended ``table_rules.FINAL_STATUSES`` ends the ladder (the solves
  after it dropped): the stage as its code runs now.

The projected wall of the ladder stage is the solves' seconds (plus each row's overhead
outside the solves: the source's NLP, the judge, refinements; from the latest attempt's
whole-search ``seconds``) over 2 workers, perfectly packed: a lower bound, under the
load the committed stage ran at (2 cores shared by 8 engineers). The projected full
table adds the first pass: the whole-search ``seconds`` of every row of the table as it
was before any ladder (``--first-pass REV``, default ``FIRST_PASS_REV``, read with
``git show``: the 270 rows of session 10, first pass and its completion stages).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import re
import statistics
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from problems.common.atomic import atomic_path
from problems.gaits.table_ladder import RUNG_MAX_CPU_S
from problems.gaits.table_rules import FINAL_STATUSES, skip_continuation
from problems.gaits.table_time import start_kind

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "results" / "gaits" / "kneed" / "table.csv"
OUT = ROOT / "results" / "bench" / "gaits_failures_rules.md"
FIRST_PASS_REV = "aa79eda"
"""The commit whose KW table is the first pass (and completion) before any ladder stage."""
NEAREST = "nearest (2+ steps)"
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
_SEGMENT = re.compile(r"(strike-release|bent-contact) ladder from \(([-+0-9.e]+) km/h, ([-+0-9.e]+) m, "
                      r"([-+0-9.e]+) deg\) in (\d+) rungs: ")
_SOLVE = re.compile(r"\(([-+0-9.e]+) km/h, ([-+0-9.e]+) m, ([-+0-9.e]+) deg\) IPOPT (\w+), (\d+) iterations, "
                    r"([0-9.]+) s")
_RUNG = re.compile(r"IPOPT \w+, \d+ iterations, [0-9.]+ s")


@dataclasses.dataclass(frozen=True)
class Solve:
    """One IPOPT solve of a ladder: rung (km/h, m, deg), IPOPT status, iterations, wall s."""
    point: tuple[float, float, float]
    status: str
    iterations: int
    seconds: float

    @property
    def converged(self) -> bool:
        return self.status in CONVERGED


@dataclasses.dataclass(frozen=True)
class Ladder:
    """One knee sequence's ladder to a row's point: its solves and how it ended ('solved',
    'judged-failed': converged at the point but not a gait, 'stopped')."""
    row: tuple[float, float, float]
    sequence: str
    solves: tuple[Solve, ...]
    end: str
    continuation: bool
    """A bent-contact ladder converted from the strike-release ladder's end."""
    latest: bool
    """Part of the row's latest attempt (whose overhead the row's ``seconds`` gives)."""
    after: str = ""
    """A continuation's: how the ladder it continues ended ('' for a first ladder)."""


def ladders(rows: Sequence[dict]) -> list[Ladder]:
    """Every ladder recorded in the rows' evidence (latest attempt and earlier ones)."""
    found = []
    for r in rows:
        point = (float(r["speed_kmh"]), float(r["step_length_m"]), float(r["slope_deg"]))
        for k, chunk in enumerate(r.get("evidence", "").split(" || ")):
            starts = list(_SEGMENT.finditer(chunk))
            for j, match in enumerate(starts):
                text = chunk[match.end(): starts[j + 1].start() if j + 1 < len(starts) else len(chunk)]
                solves = tuple(Solve((float(a), float(b), float(c)), s, int(i), float(t))
                               for a, b, c, s, i, t in _SOLVE.findall(text))
                tail = _RUNG.split(text)[-1]
                end = ("stopped" if "stopped after" in tail else
                       "solved" if re.search(r"judged on \d+ intervals: solved", tail) else "judged-failed")
                found.append(Ladder(point, match.group(1), solves, end, j > 0, k == 0, found[-1].end if j else ""))
    return found


def repeats(ladder: Ladder) -> list[tuple[Solve, Solve]]:
    """Consecutive solves at the same rung after a failed one (the same NLP, same start)."""
    return [(a, b) for a, b in zip(ladder.solves, ladder.solves[1:]) if not a.converged and a.point == b.point]


Replay = Callable[[Ladder], tuple[float, bool]]
"""A rule replayed on one ladder: (its solves' seconds under the rule, whether a ladder that
solved its point would still solve it)."""


def as_committed(ladder: Ladder) -> tuple[float, bool]:
    return sum(s.seconds for s in ladder.solves), True


def no_identical_repeat(ladder: Ladder) -> tuple[float, bool]:
    kept, previous = 0.0, None
    for s in ladder.solves:
        if previous is not None and not previous.converged and previous.point == s.point:
            break                                    # the same solve again: the ladder ends here
        kept, previous = kept + s.seconds, s
    return kept, True


def halvings(limit: int) -> Replay:
    def replay(ladder: Ladder) -> tuple[float, bool]:
        kept, failed = 0.0, 0
        for s in ladder.solves:
            kept += s.seconds
            if not s.converged:
                failed += 1
                if failed > limit:
                    return kept, ladder.end != "solved"
        return kept, True
    return replay


def rung_cap(cap: int) -> Replay:
    def replay(ladder: Ladder) -> tuple[float, bool]:
        kept = sum(s.seconds * min(s.iterations, cap) / max(s.iterations, 1) for s in ladder.solves)
        return kept, not any(s.converged and s.iterations > cap for s in ladder.solves)
    return replay


def no_continuation(ladder: Ladder) -> tuple[float, bool]:
    return (0.0, ladder.end != "solved") if ladder.continuation else as_committed(ladder)


def skipped(ladder: Ladder) -> bool:
    """Whether ``table_rules.skip_continuation`` skips this (continuation) ladder."""
    point = dict(zip(("speed_kmh", "step_length_m", "slope_deg"), ladder.row))
    return ladder.continuation and skip_continuation(point, ladder.after == "judged-failed") is not None


def continuation_rule(ladder: Ladder) -> tuple[float, bool]:
    return (0.0, ladder.end != "solved") if skipped(ladder) else as_committed(ladder)


def _kept(ladder: Ladder, final: bool) -> tuple[float, bool]:
    """Solve seconds (each at most the CPU cap) without identical repeats and, with
    ``final``, none after a rung that ended ``FINAL_STATUSES`` in a ladder no continuation
    follows; (seconds, whether a solved ladder would still solve)."""
    last = ladder.continuation or ladder.row[2] > 0
    kept, previous = 0.0, None
    for s in ladder.solves:
        if previous is not None and not previous.converged and (
                previous.point == s.point or (final and last and previous.status in FINAL_STATUSES)):
            return kept, ladder.end != "solved"
        kept, previous = kept + min(s.seconds, RUNG_MAX_CPU_S), s
    return kept, True


def stage_rules(ladder: Ladder) -> tuple[float, bool]:
    return (0.0, ladder.end != "solved") if skipped(ladder) else no_identical_repeat(ladder)


def stage_rules_cap(ladder: Ladder) -> tuple[float, bool]:
    return (0.0, ladder.end != "solved") if skipped(ladder) else _kept(ladder, False)


def stage_rules_final(ladder: Ladder) -> tuple[float, bool]:
    return (0.0, ladder.end != "solved") if skipped(ladder) else _kept(ladder, True)


RULES: tuple[tuple[str, Replay], ...] = (
    ("as committed", as_committed),
    ("no identical repeat (lossless)", no_identical_repeat),
    ("at most 1 halving", halvings(1)),
    ("no halving", halvings(0)),
    ("rung cap 80 iterations", rung_cap(80)),
    ("rung cap 60 iterations", rung_cap(60)),
    ("no bent-contact continuation", no_continuation),
    ("continuation rule (table_rules)", continuation_rule),
    ("stage's rules (no identical repeat + continuation rule)", stage_rules),
    ("stage's rules + CPU cap", stage_rules_cap),
    ("stage's rules + CPU cap + final-status rule (the code now)", stage_rules_final),
)


def overhead_s(rows: Sequence[dict], found: Sequence[Ladder]) -> float:
    """Seconds of the latest ladder attempts outside their IPOPT solves (source NLP, judge,
    refinement), from the rows' whole-search ``seconds``."""
    solves: dict[tuple, float] = {}
    for lad in found:
        if lad.latest:
            solves[lad.row] = solves.get(lad.row, 0.0) + sum(s.seconds for s in lad.solves)
    total = 0.0
    for r in rows:
        point = (float(r["speed_kmh"]), float(r["step_length_m"]), float(r["slope_deg"]))
        if point in solves and r.get("point_method", "").startswith("ladder "):
            total += max(0.0, float(r["seconds"]) - solves[point])
    return total


def first_pass_rows(rev: str) -> list[dict] | None:
    """The KW table's rows at commit ``rev`` (``git show``), None without git or that commit."""
    try:
        text = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:results/gaits/kneed/table.csv"], check=True,
                              capture_output=True, text=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return list(csv.DictReader(text.splitlines()))


def _key(r: dict) -> tuple[float, float, float]:
    return float(r["speed_kmh"]), float(r["step_length_m"]), float(r["slope_deg"])


def projection(first: Sequence[dict] | None, rev: str, ladder_s: Sequence[tuple[str, float]],
               now: Sequence[dict] = (), unladdered: tuple[int, float] = (0, 0.0)) -> list[str]:
    """The projected full-table wall (first pass + ladder stage under each rule) on 2 workers;
    ``now``: the current table's rows (what became of the points the first-pass rule skips);
    ``unladdered``: (failed rows no ladder was run on, estimated ladder s of each as
    committed): the last column adds them, each rule's at its share of the committed solve
    seconds (``ladder_s``' first entry)."""
    if not first:
        return ["", f"No first-pass table at {rev} (git show failed): no full-table projection."]
    solved = [float(r["seconds"]) for r in first if r["status"] == "solved"]
    failed = [float(r["seconds"]) for r in first if r["status"] != "solved"]
    total = sum(solved) + sum(failed)
    lines = ["", f"## Projected full table (first pass at {rev} + ladder stage), 2 workers perfectly packed", "",
             f"First pass ({len(first)} rows at {rev}): {len(solved)} solved, median {statistics.median(solved):.1f} s, "
             f"sum {sum(solved):.0f} s; {len(failed)} failed, median {statistics.median(failed):.1f} s, sum "
             f"{sum(failed):.0f} s: failures {100 * sum(failed) / total:.0f} % of {total:.0f} s "
             f"(start kinds: ``problems.gaits.table_time.start_kind``).", ""]
    current = {_key(r): r for r in now}
    kinds: dict[str, list[dict]] = {}
    for r in first:
        kinds.setdefault(start_kind(r), []).append(r)
    lines += ["| start of the first pass's search | solved | failed | failed s | skipping it is lossless |",
              "|---|---|---|---|---|"]
    skip = 0.0
    for kind, group in sorted(kinds.items()):
        won = sum(r["status"] == "solved" for r in group)
        lost_s = sum(float(r["seconds"]) for r in group if r["status"] != "solved")
        lines.append(f"| {kind} | {won} | {len(group) - won} | {lost_s:.0f} | {'yes' if not won else 'no'} |")
        if kind == NEAREST:
            skip += lost_s if not won else 0.0
    lines += ["", f"Rule 'the first pass starts no point whose only start is a solved point 2+ grid steps away "
              f"(the ladder stage takes it, in rungs)': saves {skip:.0f} s of the first pass, "
              f"{sum(r['status'] == 'solved' for r in kinds.get(NEAREST, []))} solved points lost on the committed "
              f"first pass (a kind with 1-2 rows is no evidence either way). Those points in the table now: "
              f"{sum(current.get(_key(r), {}).get('status') == 'solved' for r in kinds.get(NEAREST, []))} of "
              f"{len(kinds.get(NEAREST, []))} solved, "
              f"{sum(current.get(_key(r), {}).get('point_method', '').startswith('ladder ') for r in kinds.get(NEAREST, []))}"
              f" of them last computed by the ladder stage. The column 'with the first-pass rule' leaves out the "
              f"ladder stage's time on those points (none of them is last computed by the ladder stage in the table, so "
              f"their ladder time is unknown): it is a lower bound. So are the first two columns: the failed rows "
              f"no ladder was run on ({unladdered[0]} now) have no ladder time; the last column adds each at the "
              f"median whole-search seconds of the failed ladder rows ({unladdered[1]:.1f} s, scaled by the rule's "
              f"share of the solve seconds): an estimate, not a measurement.", "",
              "| ladder rule | first pass + ladder s | wall on 2 workers (min) | with the first-pass rule (min) | "
              "with the unladdered rows, estimated (min) | target (min) |", "|---|---|---|---|---|---|"]
    committed = ladder_s[0][1] if ladder_s else 0.0
    for name, secs in ladder_s:
        extra = unladdered[0] * unladdered[1] * (secs / committed if committed else 1.0)
        lines.append(f"| {name} | {total + secs:.0f} | {(total + secs) / 2 / 60:.0f} | "
                     f"{(total - skip + secs) / 2 / 60:.0f} | {(total + secs + extra) / 2 / 60:.0f} | 20 |")
    return lines


def report(rows: Sequence[dict], source: str, first: Sequence[dict] | None = None,
           rev: str = FIRST_PASS_REV) -> str:
    """The markdown report of the rules on the rows' ladders."""
    found = ladders(rows)
    solved = [lad for lad in found if lad.end == "solved"]
    all_solves = [s for lad in found for s in lad.solves]
    pairs = [p for lad in found for p in repeats(lad)]
    same = sum(a.status == b.status and a.iterations == b.iterations for a, b in pairs)
    extra = overhead_s(rows, found)
    base = sum(s.seconds for s in all_solves)
    by_end = {e: [lad for lad in found if lad.end == e] for e in ("solved", "judged-failed", "stopped")}
    lines = [
        "# Ladder stage: where a failed point's time goes, early-stop rules (issue 16 items 2, 3)", "",
        f"`python -m bench.gaits_failures_rules --table {source} --first-pass {rev}` (see its docstring): every ladder recorded "
        f"in the committed table's evidence, replayed under each rule. Seconds are the workers' wall seconds "
        f"under the load of the run (2 cores shared by 8 engineers).", "",
        f"{len(found)} ladders ({sum(not lad.continuation for lad in found)} strike-release or first, "
        f"{sum(lad.continuation for lad in found)} bent-contact continuations) on "
        f"{len({lad.row for lad in found})} rows; {len(all_solves)} IPOPT solves, {base:.0f} s; "
        f"overhead outside the solves of the latest attempts {extra:.0f} s.", "",
        "| ladder ended | ladders | solves | solve s | median s per ladder | failed solves' s |",
        "|---|---|---|---|---|---|"]
    for end, group in by_end.items():
        secs = [sum(s.seconds for s in lad.solves) for lad in group]
        bad = sum(s.seconds for lad in group for s in lad.solves if not s.converged)
        lines.append(f"| {end} | {len(group)} | {sum(len(lad.solves) for lad in group)} | {sum(secs):.0f} | "
                     f"{statistics.median(secs) if secs else 0:.1f} | {bad:.0f} |")
    lines += ["", f"Identical repeats (a failed rung solved again from the same start): {len(pairs)} solves, "
              f"{sum(b.seconds for _, b in pairs):.0f} s; {same} of {len(pairs)} ended with the same IPOPT status "
              f"and iteration count as the solve they repeat.", "",
              "| rule | solved ladders kept | solve s | saved s | saved % | stage wall on 2 workers (min) |",
              "|---|---|---|---|---|---|"]
    stage = []
    for name, rule in RULES:
        replayed = [rule(lad) for lad in found]
        kept = sum(ok for (_, ok), lad in zip(replayed, found) if lad.end == "solved")
        secs = sum(t for t, _ in replayed)
        stage.append((name, secs + extra))
        lines.append(f"| {name} | {kept} of {len(solved)} | {secs:.0f} | {base - secs:.0f} | "
                     f"{100 * (base - secs) / base if base else 0:.0f} | {(secs + extra) / 2 / 60:.1f} |")
    status = {(float(r["speed_kmh"]), float(r["step_length_m"]), float(r["slope_deg"])): r for r in rows}
    later = sorted({lad.row for lad in found if lad.continuation and lad.end == "judged-failed"
                    and status[lad.row]["status"] == "solved" and not status[lad.row]["point_method"].startswith("ladder")})
    lines += ["", f"Rows whose bent-contact continuation converged at the point (judged failed) and that a later stage "
              f"solved from it (the touch stage: its optimum's graze): {len(later)} "
              f"{['/'.join(f'{v:g}' for v in p) for p in later]}; the 'no bent-contact continuation' rule loses them, "
              f"the continuation rule skips {sum(skipped(lad) for lad in found if lad.row in later)} of their "
              f"continuations."]
    rule = [lad for lad in found if skipped(lad)]
    lines += ["", f"Continuations the continuation rule skips: {len(rule)} of {sum(lad.continuation for lad in found)} "
              f"({sum(lad.after == 'judged-failed' for lad in rule)} after a strike-release ladder that converged at the "
              f"point, {sum(lad.row[2] > 0 for lad in rule)} uphill); of them solved {sum(lad.end == 'solved' for lad in rule)}, "
              f"converged at the point {sum(lad.end == 'judged-failed' for lad in rule)}, with any converged rung "
              f"{sum(any(s.converged for s in lad.solves) for lad in rule)}; {sum(s.seconds for lad in rule for s in lad.solves):.0f} s."]
    caps = sorted(s.iterations for lad in solved for s in lad.solves if s.converged)
    if caps:
        lines += ["", f"Converged rungs of the solved ladders: {len(caps)}, iterations median "
                  f"{statistics.median(caps):g}, max {caps[-1]}; above 60: {sum(c > 60 for c in caps)}, above 80: "
                  f"{sum(c > 80 for c in caps)}."]
    laddered = {lad.row for lad in found}
    never = sum(r["status"] != "solved" and _key(r) not in laddered for r in rows)
    failed_s = [float(r["seconds"]) for r in rows if r["status"] != "solved"
                and r.get("point_method", "").startswith("ladder ")]
    estimate = (never, statistics.median(failed_s) if failed_s else 0.0)
    return "\n".join(lines + projection(first, rev, stage, rows, estimate)) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_failures_rules", description=__doc__.split("\n\n")[0])
    p.add_argument("--table", type=Path, default=TABLE, help="gait table CSV (default: the committed KW table)")
    p.add_argument("--out", type=Path, default=OUT, help="markdown report to write")
    p.add_argument("--first-pass", default=FIRST_PASS_REV, help=f"commit of the first-pass table (default {FIRST_PASS_REV})")
    args = p.parse_args(argv)
    if not args.table.is_file():
        print(f"error: {args.table} does not exist", file=sys.stderr)
        return 2
    with open(args.table, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    try:
        source = args.table.resolve().relative_to(ROOT)
    except ValueError:
        source = args.table
    first = first_pass_rows(args.first_pass)
    if first is None:
        print(f"error: --first-pass {args.first_pass}: no results/gaits/kneed/table.csv at that commit (git show failed)",
              file=sys.stderr)
        return 2
    text = report(rows, str(source), first, args.first_pass)
    with atomic_path(args.out) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
