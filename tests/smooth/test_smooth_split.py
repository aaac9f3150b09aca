"""The contact split (``Stage(split=True)``, :mod:`problems.smooth.split_blocks`): the
inverse dynamics' derivatives taken through the closed-form contact forces give casadi's
own gradient and exact Hessian of the whole energy (issue 12 item 6: a speed option must
not change the energy or its derivatives)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dynamics.body3d import Body3D
from dynamics.body3d.params import BodyParams
from problems.smooth.energy import sequence_energy
from problems.smooth.foot_terms import FootTerms
from problems.smooth.smoother import SmoothOptions
from problems.smooth.stage import Stage
from problems.smooth.weights import ContactConstants, Weights

UP = np.array([0.0, 0.0, 1.0])
NAMES = ("pelvis", "l_knee", "r_ankle", "l_toe")


@pytest.mark.slow
def test_split_gradient_and_exact_hessian_are_casadis():
    """T = 5 at 30 Hz with the foot terms and the feet's force channels (every residual row of
    the split), the feet partly in the ground (the touch factor and the distance gate between
    0 and 1 at some sole points, saturated at others, as test_smooth_energy's exact-Hessian
    case): the gradient to 1e-12 of its largest entry, the exact Hessian along 3 random
    directions v to 1e-11 of its largest entry times |v|_1 (test_smooth_energy's entrywise
    standard for the unsplit blocks); the split's residuals are the unsplit ones to rounding
    (their largest entry to 1e-12)."""
    body = Body3D(BodyParams(1.7, 70.0, "male"))
    T = 5
    contact = ContactConstants(foot=FootTerms())
    stage = Stage(body, NAMES, UP, T, 30.0, Weights(), contact=contact, contact_segments=("l_foot", "r_foot"),
                  hessian="exact", threads=1, split=True)
    rng = np.random.default_rng(0)
    q = np.tile(body.reference_q(), (T, 1)) + 0.05 * rng.standard_normal((T, body.n_q))
    q[:, 0] += 0.04 * np.arange(T)
    q[:, 2] -= 0.1 + 0.01 * np.arange(T)
    soles = [k for k, seg in enumerate(body.contact_point_segments) if seg in ("l_foot", "r_foot")]
    heights = np.concatenate([np.asarray(body.contact_points(qt))[2, soles] for qt in q])
    offset = float(np.median(heights))
    touch = 0.5 * (1 + np.tanh(-0.5 * contact.touch_zeta * (heights - offset - contact.touch_height)))
    assert np.mean((touch > 0.02) & (touch < 0.98)) > 0.2 and np.mean(touch >= 0.98) > 0.5
    x = stage.pack(q, np.array([0.02, -0.01, offset, 0.01, 0.02, 2.3, 0.7, 0.7]))
    p = stage.parameters(0.3 * rng.standard_normal((T, 4, 3)), rng.uniform(0.5, 1, (T, 4)),
                         q + 0.1 * rng.standard_normal(q.shape))
    xs, ps = ca.MX.sym("x", stage.n_x), ca.MX.sym("p", stage.n_p)
    terms = sequence_energy(stage.fns, *stage._split(xs, ps))
    assert all(float(ca.Function("e", [xs, ps], [terms[k]])(x, p)) > 0 for k in ("root", "foot", "force_smooth"))
    f = sum(terms.values())
    V = rng.standard_normal((stage.n_x, 3))
    # the exact Hessian along 3 random directions by casadi (forward over reverse of the whole energy:
    # its full Hessian would cost 14 s CPU to build)
    g = ca.gradient(f, xs)
    value, gradient, HV = (np.asarray(v) for v in ca.Function(
        "h", [xs, ps], [f, g, ca.jtimes(g, xs, ca.DM(V))])(x, p))
    f_stage, g_stage = stage.value_and_gradient(x, p)
    assert f_stage == pytest.approx(float(value[0, 0]), rel=1e-13)
    assert np.abs(g_stage - gradient.ravel()).max() <= 1e-12 * np.abs(gradient).max()
    H = stage.hessian_dense(x, p)
    # within what entries off by 1e-11 of the largest could give
    assert np.all(np.abs(H @ V - HV).max(axis=0) <= 1e-11 * np.abs(H).max() * np.abs(V).sum(axis=0))
    X = x[: T * body.n_q].reshape(T, body.n_q)
    Q = ca.DM(X.T)
    y = np.asarray(stage.fns.dynamics.map(T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], x[T * body.n_q:])[1])
    y_split = stage._blocks.at(x, p).y[:, :y.shape[0]].T
    assert np.abs(y_split - y).max() <= 1e-12 * np.abs(y).max()


def test_split_needs_the_distributed_contact():
    with pytest.raises(ValueError, match="distributed"):
        SmoothOptions(contact_split=True, contact=ContactConstants(model="law"))
