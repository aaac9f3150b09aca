"""Property-based tests of dynamics.quaternion on numpy, casadi DM, SX and MX.

Each property is written once as a function of its inputs and evaluated through
``evaluate(backend, fn, *args)``: numpy arrays directly, DM arguments directly, and SX / MX
by building a ``casadi.Function`` of symbolic arguments and calling it with the numbers.
Random unit quaternions are normalised Gaussian 4-vectors (norm kept above 0.1).
"""

from typing import Callable

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dynamics import quaternion as qn

TOL = 1e-12
BACKENDS = ("numpy", "DM", "SX", "MX")
CASADI_TYPES = (ca.SX, ca.MX, ca.DM)

QUATERNION = settings(max_examples=40, deadline=None, database=None, derandomize=True)
"""The property tests' settings (a decorator, not a loaded profile: other files keep theirs). No example
database and derandomized: the two pytest-xdist workers share no ./.hypothesis state and every run draws
the same 40 examples, so a result never depends on an earlier run."""


def _to_numpy(value: object) -> np.ndarray:
    arr = np.array(value, dtype=float)
    return arr[:, 0] if arr.ndim == 2 and arr.shape[1] == 1 else arr


def evaluate(backend: str, fn: Callable, *args: np.ndarray) -> np.ndarray:
    """``fn(*args)`` computed with the given backend, returned as numpy."""
    if backend == "numpy":
        return _to_numpy(fn(*args))
    if backend == "DM":
        return _to_numpy(fn(*(ca.DM(a) for a in args)))
    sym = {"SX": ca.SX, "MX": ca.MX}[backend]
    symbols = [sym.sym(f"a{i}", *np.atleast_1d(a).shape) for i, a in enumerate(args)]
    function = ca.Function("f", symbols, [fn(*symbols)])
    return _to_numpy(function(*args))


def pure(x):
    """The quaternion (0, x) in the type of x (test-side, independent of the module)."""
    if isinstance(x, CASADI_TYPES):
        return ca.vertcat(0, x)
    return np.concatenate(([0.0], x))


def vector_part(q):
    return q[1:]


def matmul(a, b):
    return ca.mtimes(a, b) if isinstance(a, CASADI_TYPES) or isinstance(b, CASADI_TYPES) else a @ b


def _gaussian(seed: int, n: int) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal(n)


def _unit(seed: int) -> np.ndarray:
    v = _gaussian(seed, 4)
    while np.linalg.norm(v) < 0.1:
        seed += 1
        v = _gaussian(seed, 4)
    return v / np.linalg.norm(v)


def _close(a, b, tol=TOL) -> bool:
    return np.allclose(a, b, rtol=0, atol=tol)


seeds = st.integers(0, 2**32 - 1)
unit_quaternions = seeds.map(_unit)
quaternions = seeds.map(lambda s: _unit(s) * np.random.default_rng(s + 7).uniform(0.5, 2.0))
vectors3 = seeds.map(lambda s: _gaussian(s, 3))
vectors4 = seeds.map(lambda s: _gaussian(s, 4))
backends = pytest.mark.parametrize("backend", BACKENDS)


@backends
@QUATERNION
@given(q=quaternions)
def test_rotation_matrix_orthonormal_and_scaled_for_non_unit(backend, q):
    ru = evaluate(backend, lambda a: qn.rotation_matrix(qn.normalize(a)), q)
    assert _close(ru @ ru.T, np.eye(3))
    assert abs(np.linalg.det(ru) - 1) <= TOL
    # a non-unit q gives the same rotation times ||q||^2
    r = evaluate(backend, qn.rotation_matrix, q)
    assert _close(r, (q @ q) * ru, TOL * (q @ q))


@backends
@QUATERNION
@given(q=unit_quaternions, x=vectors3)
def test_rotation_matrix_equals_sandwich_product(backend, q, x):
    def sandwich(q, x):
        return vector_part(qn.product(qn.product(q, pure(x)), qn.conjugate(q)))

    expected = evaluate(backend, sandwich, q, x)
    assert _close(evaluate(backend, lambda q, x: matmul(qn.rotation_matrix(q), x), q, x), expected)
    assert _close(evaluate(backend, qn.rotate, q, x), expected)


@backends
@QUATERNION
@given(q=quaternions)
def test_rotation_matrix_is_block_of_Q_Qbar_transpose(backend, q):
    # (2.53): diag(1, R) = Q(q) Qbar(q)^T for unit q; homogeneous: ||q||^2 diag(1, R(q/||q||))
    m = evaluate(backend, lambda q: matmul(qn.Q(q), qn.Qbar(q).T), q)
    r = evaluate(backend, qn.rotation_matrix, q)
    assert _close(m[1:, 1:], r, TOL * (q @ q))
    assert _close(m[0], [q @ q, 0, 0, 0], TOL * (q @ q))


@backends
@QUATERNION
@given(q0=vectors4, q1=vectors4)
def test_quaternion_matrices_give_the_product(backend, q0, q1):
    expected = evaluate(backend, qn.product, q0, q1)
    assert _close(evaluate(backend, lambda a, b: matmul(qn.Q(a), b), q0, q1), expected)
    assert _close(evaluate(backend, lambda a, b: matmul(qn.Qbar(b), a), q0, q1), expected)


@backends
@QUATERNION
@given(q0=vectors4, q1=vectors4)
def test_Q_and_Qbar_commute(backend, q0, q1):
    left = evaluate(backend, lambda a, b: matmul(qn.Q(a), qn.Qbar(b)), q0, q1)
    right = evaluate(backend, lambda a, b: matmul(qn.Qbar(b), qn.Q(a)), q0, q1)
    assert _close(left, right)


@backends
@QUATERNION
@given(q=vectors4)
def test_matrices_of_conjugate_are_transposes(backend, q):
    assert _close(evaluate(backend, lambda a: qn.Q(qn.conjugate(a)), q), evaluate(backend, qn.Q, q).T)
    assert _close(evaluate(backend, lambda a: qn.Qbar(qn.conjugate(a)), q), evaluate(backend, qn.Qbar, q).T)


@backends
@QUATERNION
@given(q0=vectors4, q1=vectors4, q2=vectors4)
def test_product_is_associative(backend, q0, q1, q2):
    left = evaluate(backend, lambda a, b, c: qn.product(qn.product(a, b), c), q0, q1, q2)
    right = evaluate(backend, lambda a, b, c: qn.product(a, qn.product(b, c)), q0, q1, q2)
    assert _close(left, right, 10 * TOL)


@backends
@QUATERNION
@given(q=quaternions)
def test_inverse_and_normalize(backend, q):
    one = np.array([1.0, 0, 0, 0])
    assert _close(evaluate(backend, lambda a: qn.product(qn.inverse(a), a), q), one)
    assert _close(evaluate(backend, lambda a: qn.product(a, qn.inverse(a)), q), one)
    u = evaluate(backend, qn.normalize, q)
    assert abs(u @ u - 1) <= TOL
    inverse_of_unit = evaluate(backend, lambda a: qn.inverse(qn.normalize(a)), q)
    assert _close(inverse_of_unit, evaluate(backend, qn.conjugate, u))


@backends
@QUATERNION
@given(q=unit_quaternions, w=vectors3)
def test_angular_velocity_round_trips_from_omega(backend, q, w):
    def body(q, w):
        return qn.body_angular_velocity(q, qn.qdot_from_body_angular_velocity(q, w))

    def world(q, w):
        return qn.world_angular_velocity(q, qn.qdot_from_world_angular_velocity(q, w))

    assert _close(evaluate(backend, body, q, w), w)
    assert _close(evaluate(backend, world, q, w), w)


@backends
@QUATERNION
@given(q=unit_quaternions, v=vectors4)
def test_angular_velocity_round_trips_from_tangent_qdot(backend, q, v):
    qdot = evaluate(backend, qn.project_velocity, q, v)
    assert abs(qdot @ q) <= TOL
    def via_body(q, d):
        return qn.qdot_from_body_angular_velocity(q, qn.body_angular_velocity(q, d))

    def via_world(q, d):
        return qn.qdot_from_world_angular_velocity(q, qn.world_angular_velocity(q, d))

    assert _close(evaluate(backend, via_body, q, qdot), qdot)
    assert _close(evaluate(backend, via_world, q, qdot), qdot)


@backends
@QUATERNION
@given(q=unit_quaternions, w=vectors3)
def test_world_omega_is_rotated_body_omega(backend, q, w):
    qdot = evaluate(backend, qn.qdot_from_body_angular_velocity, q, w)
    world = evaluate(backend, qn.world_angular_velocity, q, qdot)
    assert _close(world, qn.rotation_matrix(q) @ w)
    assert _close(evaluate(backend, qn.qdot_from_world_angular_velocity, q, world), qdot)


@backends
@QUATERNION
@given(q=unit_quaternions, step=vectors4, dt=st.floats(1e-3, 0.5))
def test_finite_difference_is_tangent(backend, q, step, dt):
    q_next = qn.normalize(q + 0.3 * step)
    qdot = evaluate(backend, lambda a, b: qn.finite_difference(a, b, dt), q, q_next)
    scale = max(1.0, np.abs(qdot).max())
    assert abs(qdot @ q) <= TOL * scale
    # invariant to the sign of q_next
    flipped = evaluate(backend, lambda a, b: qn.finite_difference(a, -b, dt), q, q_next)
    assert _close(flipped, qdot, TOL * scale)


def _constant_rate_motion(q0: np.ndarray, omega_body: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """q(t) = q0 o exp(omega' t) and its exact derivative 1/2 q(t) o (0, omega')."""
    rate = np.linalg.norm(omega_body)
    q = qn.product(q0, qn.from_axis_angle(omega_body, rate * t))
    return q, 0.5 * qn.product(q, pure(omega_body))


@backends
@QUATERNION
@given(q0=unit_quaternions, w=vectors3, t=st.floats(0.0, 2.0))
def test_finite_difference_converges_for_constant_angular_velocity(backend, q0, w, t):
    errors = []
    for dt in (0.04, 0.02, 0.01):
        q_t, qdot_true = _constant_rate_motion(q0, w, t)
        q_next, _ = _constant_rate_motion(q0, w, t + dt)
        qdot = evaluate(backend, lambda a, b: qn.finite_difference(a, b, dt), q_t, q_next)
        # exact for this motion: qdot_true * tan(theta/2) / (theta/2), theta = |w| dt
        half = np.linalg.norm(w) * dt / 2
        assert _close(qdot, qdot_true * np.tan(half) / half, 1e-11)
        errors.append(np.linalg.norm(qdot - qdot_true))
    # second order here (the radial part of qddot is removed exactly), hence at least O(dt)
    if errors[-1] > 1e-12:
        assert all(3.8 < coarse / fine < 4.2 for coarse, fine in zip(errors, errors[1:]))


@pytest.mark.parametrize(
    "fn, shapes",
    [
        (qn.product, (4, 4)),
        (qn.conjugate, (4,)),
        (qn.inverse, (4,)),
        (qn.normalize, (4,)),
        (qn.squared_norm, (4,)),
        (qn.Q, (4,)),
        (qn.Qbar, (4,)),
        (qn.skew, (3,)),
        (qn.rotation_matrix, (4,)),
        (qn.rotate, (4, 3)),
        (qn.from_axis_angle, (3, 1)),
        (qn.project_velocity, (4, 4)),
        (qn.body_angular_velocity, (4, 4)),
        (qn.world_angular_velocity, (4, 4)),
        (qn.qdot_from_body_angular_velocity, (4, 3)),
        (qn.qdot_from_world_angular_velocity, (4, 3)),
        (lambda a, b: qn.finite_difference(a, b, 0.01), (4, 4)),
    ],
)
@QUATERNION
@given(seed=seeds)
def test_backends_agree(fn, shapes, seed):
    rng = np.random.default_rng(seed)
    args = [rng.standard_normal(n) if n > 1 else float(rng.standard_normal()) for n in shapes]
    expected = np.asarray(fn(*args))
    for backend in ("DM", "SX", "MX"):
        got = evaluate(backend, fn, *args)
        assert _close(got.reshape(expected.shape), expected, TOL * max(1.0, np.abs(expected).max()))


def test_known_rotations_fix_the_sign_conventions():
    # +90 degrees about z maps x to y (right-handed, body-to-world)
    qz = qn.from_axis_angle(np.array([0.0, 0.0, 2.0]), np.pi / 2)
    assert _close(qn.rotate(qz, np.array([1.0, 0, 0])), [0, 1, 0], 1e-15)
    # +90 degrees about y maps z to x: entry (1, 3) of R is 2(xz + wy) = 1 (printed 2.54: 2(xz - wy))
    qy = qn.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.pi / 2)
    assert _close(qn.rotation_matrix(qy)[0, 2], 1.0, 1e-15)
    # spinning about z at 1 rad/s: omega = omega' = (0, 0, 1)
    qdot = qn.qdot_from_body_angular_velocity(qz, np.array([0.0, 0, 1]))
    assert _close(qn.world_angular_velocity(qz, qdot), [0, 0, 1], 1e-15)


def test_numpy_batches_match_single_evaluations():
    rng = np.random.default_rng(3)
    qs, ws = rng.standard_normal((5, 2, 4)), rng.standard_normal((5, 2, 3))
    batch_r = qn.rotation_matrix(qs)
    batch_x = qn.rotate(qs, ws)
    batch_qdot = qn.qdot_from_body_angular_velocity(qs, ws)
    assert batch_r.shape == (5, 2, 3, 3) and batch_x.shape == (5, 2, 3) and batch_qdot.shape == (5, 2, 4)
    for i in range(5):
        for j in range(2):
            assert _close(batch_r[i, j], qn.rotation_matrix(qs[i, j]), 0)
            assert _close(batch_x[i, j], qn.rotate(qs[i, j], ws[i, j]), 0)
            assert _close(batch_qdot[i, j], qn.qdot_from_body_angular_velocity(qs[i, j], ws[i, j]), 0)


def test_finite_difference_sequence_flips_to_one_half_space():
    rng = np.random.default_rng(11)
    w, dt = np.array([0.3, -1.2, 2.0]), 1 / 60
    q0 = _unit(5)
    smooth = np.array([_constant_rate_motion(q0, w, k * dt)[0] for k in range(40)])
    flips = np.where(rng.random(40) < 0.5, -1.0, 1.0)
    flips[0] = 1.0
    q, qdot = qn.finite_difference_sequence(smooth * flips[:, None], dt)
    assert q.shape == (40, 4) and qdot.shape == (39, 4)
    assert _close(q, smooth, 1e-15)
    assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) > 0)
    assert np.all(np.abs(np.einsum("ij,ij->i", qdot, q[:-1])) <= TOL)
    for t in range(39):
        assert _close(qdot[t], qn.finite_difference(smooth[t], smooth[t + 1], dt), 1e-13)
    omega = qn.body_angular_velocity(q[:-1], qdot)
    assert _close(omega, np.broadcast_to(w, omega.shape), 1e-3)


@pytest.mark.parametrize(
    "call",
    [
        lambda: qn.product(np.zeros(3), np.zeros(4)),
        lambda: qn.rotate(np.zeros(4), np.zeros(4)),
        lambda: qn.skew(ca.SX.sym("v", 4)),
        lambda: qn.Q(ca.DM.zeros(2, 2)),
        lambda: qn.finite_difference_sequence(np.zeros(4), 0.1),
    ],
)
def test_wrong_shapes_raise(call):
    with pytest.raises(ValueError):
        call()
