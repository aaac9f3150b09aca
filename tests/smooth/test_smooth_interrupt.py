"""A SIGINT during a stage's IPOPT solve stops the smoother (issue 12 item 3): IPOPT turns a
KeyboardInterrupt raised in its Python callbacks into a failed status
(NonIpopt_Exception_Thrown), which the smoother would have taken for a failed stage and
continued; :meth:`problems.smooth.stage.Stage.solve` re-raises it."""

from __future__ import annotations

import math
import os
import signal

import numpy as np
import pytest

from dynamics.body3d import Body3D
from dynamics.body3d.params import BodyParams
from problems.smooth.stage import Stage
from problems.smooth.weights import Weights

UP = np.array([0.0, 0.0, 1.0])


@pytest.mark.slow
def test_sigint_during_ipopt_raises_keyboard_interrupt():
    body = Body3D(BodyParams(1.7, 70.0, "male"))
    names = ("pelvis", "l_ankle", "r_ankle", "neck")
    T = 4
    # without the certificate (its exact blocks cost more to build than the rest of the test;
    # the interrupt's path through IPOPT's callbacks does not depend on it)
    stage = Stage(body, names, UP, T, 30.0, Weights(), contact_segments=("l_foot", "r_foot"),
                  max_iterations=50, threads=1, certify=False)
    q = np.tile(body.reference_q(), (T, 1))
    y = np.tile(np.asarray(body.landmarks(q[0])).T[[body.landmark_names.index(n) for n in names]], (T, 1, 1))
    p = stage.parameters(y, np.ones((T, len(names))), q)
    theta = np.array([0.0, 0.0, -1.0, 0.0, 0.0, math.log(10.0), math.log(2.0), math.log(2.0)])
    lower, upper = np.r_[-0.5, -0.5, -1.25, -0.5, -0.5, theta[5:]], np.r_[0.5, 0.5, -0.75, 0.5, 0.5, theta[5:]]
    calls = []
    hessian = stage.hessian_nonzeros

    def interrupted_at_the_second_hessian(x, p, exact=None):
        calls.append(1)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGINT)       # delivered to this (main) thread
        return hessian(x, p, exact)

    stage.hessian_nonzeros = interrupted_at_the_second_hessian
    start = q + 0.01 * np.random.default_rng(0).standard_normal(q.shape)
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt, match="interrupted"):
        stage.solve(start, theta, p, lower, upper)
    assert len(calls) == 2                            # IPOPT stopped at the interrupt
    assert signal.getsignal(signal.SIGINT) is before  # the caller's handler is back
    # without an interrupt the same stage solves on (no handler left behind)
    calls.append(1)
    sol = stage.solve(start, theta, p, lower, upper)
    assert sol.iterations > 1
