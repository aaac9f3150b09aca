"""Constraint rows of an NLP collected with their bounds and a kind label per row (the
multipliers are read by kind: ``bench.gaits_exact_diagnose.pressing``)."""

from __future__ import annotations

import casadi as ca
import numpy as np


class ConstraintRows:
    """lo <= g <= hi rows appended block by block; ``kind`` labels the rows added next."""

    def __init__(self) -> None:
        self.g, self.lb, self.ub = [], [], []
        self.kind, self.kinds = "", []

    def bounded(self, expr, lo, hi) -> None:
        """lo <= expr <= hi elementwise; ``lo``/``hi`` scalars or one value per element."""
        expr = ca.vec(expr)
        n = expr.shape[0]
        if n == 0:
            return
        self.g.append(expr)
        self.kinds.extend([self.kind] * n)
        self.lb.append(np.broadcast_to(np.asarray(lo, dtype=float), (n,)).copy())
        self.ub.append(np.broadcast_to(np.asarray(hi, dtype=float), (n,)).copy())

    def equal(self, expr) -> None:
        """Rows ``expr`` == 0 (equality constraints of the current kind)."""
        self.bounded(expr, 0.0, 0.0)

    def at_least(self, expr) -> None:
        """Rows ``expr`` >= 0 (inequality constraints of the current kind)."""
        self.bounded(expr, 0.0, np.inf)

    def at_most(self, expr) -> None:
        """Rows ``expr`` <= 0 (inequality constraints of the current kind)."""
        self.bounded(expr, -np.inf, 0.0)

    def stacked(self) -> tuple[ca.MX, np.ndarray, np.ndarray]:
        """All rows so far as (g, lbg, ubg): the NLP's constraint vector and its bounds."""
        return ca.vertcat(*self.g), np.concatenate(self.lb), np.concatenate(self.ub)
