"""What watches IPOPT during a smoother stage: the converged-stage stop and SIGINT.

:class:`StageMonitor` is IPOPT's iteration callback that stops a stage once the decrease the
Gauss-Newton model still promises is within the tolerance (status :data:`CONVERGED`; why
IPOPT's own test cannot be used: :mod:`problems.smooth.stage`); :func:`recorded_interrupts`
makes a Ctrl-C during IPOPT stop the smoother instead of ending the stage as failed.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator

import numpy as np

from ocp.solve import IterationCallback


DECREMENT_CHECK = 1.0
"""The Gauss-Newton decrement is checked at iterates where the energy changed by less than
this many tolerances since the previous iterate (a check costs about a Hessian evaluation;
while the energy still falls by more, the model's remaining decrease is larger too). IPOPT's
own acceptable-level stop needs 5 such iterates in a row and then only says the energy
stalled; this stop says the stage converged (on the 0.5 s walk at 30 Hz, Table 6.1: 31 of
its 32 iterations, checking at every iterate whose energy changed by less than 10 tolerances,
9 checks)."""
CONVERGED = "Converged_Exact_Newton_Decrement"
"""The stage's status when the monitor stopped IPOPT at an iterate the exact Newton decrement
certifies (a stage built with ``certify``: :meth:`problems.smooth.stage.Stage.remaining_decrease`)."""
CONVERGED_GN = "Converged_Gauss_Newton_Decrement"
"""The status of a stage without ``certify`` stopped where the Gauss-Newton decrement is
within the tolerance (a model's verdict, not a certificate)."""
HANDOVER = "Gauss_Newton_Decrement_Not_Certified"
"""Where the Gauss-Newton model says converged and the exact decrement does not: the first
run stops there (as it did before the certificate: going on with Gauss-Newton did not
certify the 1 s walk's 30 Hz stage after two restarts) and the stage's second (``polish``)
run, if any, goes on from it; without one the stage ends not converged."""


class StageMonitor(IterationCallback):
    """IPOPT's iteration callback: after every iteration, where the energy changed by less
    than ``DECREMENT_CHECK`` times the tolerance (relative) since the previous one, a
    decrement (:meth:`Stage.remaining_decrease`) is computed at the iterate: the model's the
    run was started with ("gauss-newton" or "exact"), and where the Gauss-Newton one is
    within the tolerance on a stage with ``certify``, the exact one too. IPOPT is stopped
    where the certificate (exact on a stage with ``certify``, else the model's) is within
    the tolerance (the stage has converged), and where Gauss-Newton is and the certificate
    is not (``HANDOVER``)."""

    def __init__(self, stage):
        IterationCallback.__init__(self, stage.n_x, 0, stage.n_p)
        self._stage = stage
        self.reset(None)
        self.construct("smooth_monitor", {})

    def reset(self, context, model: str = "gauss-newton") -> None:
        """Start of a solve: ``context`` = (p, lbx, ubx) of it (None: checks off), ``model``
        the decrement checked first."""
        self.context, self.model, self.previous, self.converged, self.checks = context, model, None, None, 0
        self.uncertified = None

    def eval(self, arg):
        if self.context is None:
            return [0]
        f = float(arg[1])
        previous, self.previous = self.previous, f
        scale = self._stage.tolerance * max(1.0, abs(f))
        if previous is None or abs(previous - f) > DECREMENT_CHECK * scale:
            return [0]
        x = np.asarray(arg[0]).ravel()
        p, lbx, ubx = self.context
        self.checks += 1
        stage = self._stage
        remaining = stage.remaining_decrease(x, p, lbx, ubx, model=self.model)
        if remaining > scale:
            return [0]
        if self.model == "exact" or not stage.certify:
            self.converged = (x.copy(), remaining, CONVERGED if self.model == "exact" else CONVERGED_GN)
            return [1]
        certificate = stage.remaining_decrease(x, p, lbx, ubx, model="exact")
        if certificate <= scale:
            self.converged = (x.copy(), certificate, CONVERGED)
            return [1]
        self.uncertified = (x.copy(), certificate)
        return [1]


@contextmanager
def recorded_interrupts() -> Iterator[list[int]]:
    """Record a SIGINT received inside the block (yields the list it is appended to).

    A KeyboardInterrupt raised inside one of IPOPT's Python callbacks (the Hessian, the
    monitor) is caught by casadi and ends the solve as an ordinary failed status
    (``NonIpopt_Exception_Thrown``): the caller would then go on to the next stage or clip.
    The handler installed here notes the signal and then acts as the one it replaces
    (Python's default raises KeyboardInterrupt), so that :meth:`Stage.solve` can re-raise
    the interrupt once IPOPT has returned. Only in the main thread (signal handlers can be
    set only there); elsewhere the block runs unchanged."""
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return
    previous = signal.getsignal(signal.SIGINT)

    def handler(signum, frame):
        received.append(signum)
        if callable(previous):
            previous(signum, frame)
        elif previous != signal.SIG_IGN:
            raise KeyboardInterrupt

    signal.signal(signal.SIGINT, handler)
    try:
        yield received
    finally:
        signal.signal(signal.SIGINT, previous)
