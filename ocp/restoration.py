"""An IPOPT iteration callback that stops a solve going nowhere: at its n-th entry into
IPOPT's restoration phase, or at a wall-clock deadline.

Why restoration entries: IPOPT enters its feasibility-restoration phase when the filter
line search cannot make progress. On the Kneed Walker's step NLP (``bench.gaits_failures``,
KW table points started as a table starts them) no warm solve that converged to a gait
entered it more than 3 times (14 such solves, 30-162 iterations), no converged one more
than 8, while those that ran to their 300 iterations without converging entered it 9-21
times and spent 25-260 s each,
their last iterations the slowest (tiny steps, dual infeasibility 1e9-1e15, MUMPS
reallocating its workspace: one iteration took 188 s). IPOPT's own ``max_resto_iter``
counts successive restoration iterations, and those solves' restoration runs were short
(2-5 iterations each), so it cannot tell them apart (a cap of 10 would stop 3 of the 12).

How it counts: IPOPT calls the iteration callback once more, with the iterate unchanged,
when it enters the restoration phase and again when it leaves it; a call whose x equals
the previous call's exactly is such a boundary, and the phases entered are (boundaries +
1) // 2 (12 converged solves: exactly 2 boundaries per phase). The deadline is checked at
every call, restoration iterations included (``max_wall_time`` is IPOPT's, checked
between iterations).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ocp.solve import IterationCallback

RESTORATIONS_EXCEEDED = "Restoration_Phases_Exceeded"
"""Solution status of a solve stopped at its ``max_entries``-th restoration entry."""
DEADLINE_EXCEEDED = "Maximum_WallTime_Exceeded"
"""Solution status of a solve stopped at the deadline (IPOPT's own name for its cap)."""


class RestorationWatch(IterationCallback):
    """Stops IPOPT at the ``max_entries``-th restoration-phase entry (None: never) or once
    ``time.perf_counter()`` passes ``deadline`` (s). ``arm`` before each solve;
    ``stop_status`` is then the status to report if the solve ended by a user stop."""

    def __init__(self, n_x: int, n_g: int, n_p: int):
        IterationCallback.__init__(self, n_x, n_g, n_p)
        self.max_entries: int | None = None
        self.deadline = math.inf
        self.boundaries = 0
        self.stop_status: str | None = None
        self._previous: np.ndarray | None = None
        self.construct("restoration_watch", {})

    @property
    def entries(self) -> int:
        """Restoration phases entered so far (each is entered and left with a repeated iterate)."""
        return (self.boundaries + 1) // 2

    def arm(self, max_entries: int | None = None, deadline: float = math.inf) -> None:
        self.max_entries, self.deadline = max_entries, deadline
        self.boundaries, self.stop_status, self._previous = 0, None, None

    def eval(self, arg):
        x = np.asarray(arg[0]).ravel()
        if self._previous is not None and np.array_equal(x, self._previous):
            self.boundaries += 1
        self._previous = x.copy()
        if self.max_entries is not None and self.entries >= self.max_entries:
            self.stop_status = RESTORATIONS_EXCEEDED
        elif time.perf_counter() > self.deadline:
            self.stop_status = DEADLINE_EXCEEDED
        return [0 if self.stop_status is None else 1]
