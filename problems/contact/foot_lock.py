"""Keep the feet where they were while the centre of mass is moved (``problems.contact.ballistic``).

Shifting the root translation by delta(t) moves every segment, the stance foot too: on the
DeepMimic run the Newtonian path differs from the clip's by up to 3.5 cm, so a foot in
contact would slide and bob by that much. Here each leg's coordinates (hip quaternion,
knee, ankle flexion and pronation: 6 degrees of freedom, as many as the foot's pose) are
solved per frame so that the foot's landmarks (ankle, heel, toe, ball) follow a target,
by damped Gauss-Newton from the current pose: the original foot path while the foot is in
contact (moved by ``foot_offset``, e.g. onto the built clip's ground: ``newtonian_clip``),
the shifted one far from contact, with a cosine blend over ``BLEND_S`` on each side of a
contact, so that nothing jumps. The legs' own mass moves the centre of mass
again, so ``lock_feet`` alternates the root shift and the leg solves until the centre of
mass is on the path to ``tolerance``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from dynamics.body3d import Body3D
from problems.contact.ballistic import Path, centre_of_mass

BLEND_S = 0.05
"""s: width of the blend between the original and the shifted foot path on each side of a contact."""
FOOT_LANDMARKS = ("ankle", "heel", "toe", "mtp")


def leg_coordinates(body: Body3D, side: str) -> np.ndarray:
    """Indices in q of one leg's coordinates (``side`` "l" or "r")."""
    names = [f"{side}_hip_qw", f"{side}_hip_qx", f"{side}_hip_qy", f"{side}_hip_qz", f"{side}_knee",
             f"{side}_ankle_flex", f"{side}_ankle_pron"]
    return np.array([body.q_names.index(n) for n in names])


def _foot_function(body: Body3D, side: str) -> ca.Function:
    """q -> (the side's foot landmarks stacked (12), their Jacobian by the leg coordinates)."""
    q = ca.SX.sym("q", body.n_q)
    rows = [body.landmark_names.index(f"{side}_{name}") for name in FOOT_LANDMARKS]
    points = body.landmarks(q)[:, rows]
    stacked = ca.vec(points)
    return ca.Function("foot", [q], [stacked, ca.jacobian(stacked, q[leg_coordinates(body, side).tolist()])])


def contact_weight(t: np.ndarray, contact: np.ndarray, blend: float = BLEND_S) -> np.ndarray:
    """(T,) in [0, 1]: 1 on contact frames, a cosine ramp to 0 within ``blend`` seconds of them."""
    t = np.asarray(t, float)
    times = t[np.asarray(contact, bool)]
    if len(times) == 0:
        return np.zeros(len(t))
    distance = np.min(np.abs(t[:, None] - times[None, :]), axis=1)
    return np.where(distance >= blend, 0.0, 0.5 * (1.0 + np.cos(np.pi * np.minimum(distance / blend, 1.0))))


def solve_leg(foot: ca.Function, q: np.ndarray, columns: np.ndarray, target: np.ndarray,
              iterations: int = 40, damping: float = 1e-4) -> np.ndarray:
    """The pose q with the leg's coordinates moved so that the foot landmarks reach
    ``target`` (12,) in the least-squares sense: Levenberg-Marquardt from q (a step is
    kept only if it lowers the residual; the hip quaternion renormalised). A target out
    of the leg's reach ends at the closest pose, not at a diverged one."""
    q = np.array(q, float)
    value, jacobian = (np.asarray(x) for x in foot(q))
    residual = value.ravel() - target
    cost = residual @ residual
    for _ in range(iterations):
        if np.max(np.abs(residual)) < 1e-10:
            break
        normal = jacobian.T @ jacobian
        step = np.linalg.solve(normal + damping * (np.diag(np.diag(normal)) + 1e-9 * np.eye(len(columns))),
                               jacobian.T @ residual)
        trial = q.copy()
        trial[columns] -= step
        trial[columns[:4]] /= np.linalg.norm(trial[columns[:4]])
        value_t, jacobian_t = (np.asarray(x) for x in foot(trial))
        residual_t = value_t.ravel() - target
        if residual_t @ residual_t < cost:
            q, jacobian, residual, cost = trial, jacobian_t, residual_t, residual_t @ residual_t
            damping = max(damping / 3.0, 1e-9)
        else:
            damping *= 10.0
            if damping > 1e6:
                break
    return q


def lock_feet(body: Body3D, q: np.ndarray, t: np.ndarray, path: Path, contact: dict,
              tolerance: float = 1e-9, max_rounds: int = 30, foot_offset: dict | None = None) -> np.ndarray:
    """Poses whose centre of mass follows ``path`` (to ``tolerance`` m) with each foot on its
    original path where ``contact[side]`` (bool (T,), side "l"/"r") and blended around it.
    ``q`` are the original poses; ``foot_offset[side]`` (T, 3) m, if given, translates that
    foot's original path on the frames where it is held (weight > 0)."""
    q = np.asarray(q, float)
    target_com = path.derivative(t)
    original = {side: np.array([np.asarray(_foot_function(body, side)(qk)[0]).ravel() for qk in q]) for side in contact}
    held = original if foot_offset is None else {
        side: path_k + np.tile(np.asarray(foot_offset[side], float), len(FOOT_LANDMARKS)) for side, path_k in original.items()}
    out = q.copy()
    out[:, :3] += target_com - centre_of_mass(body, q)
    shift = out[:, :3] - q[:, :3]
    weights = {side: contact_weight(t, mask) for side, mask in contact.items()}
    feet = {side: _foot_function(body, side) for side in contact}
    for _ in range(max_rounds):
        for side, weight in weights.items():
            columns = leg_coordinates(body, side)
            for k in np.flatnonzero(weight > 0):
                moved = original[side][k] + np.tile(shift[k], len(FOOT_LANDMARKS))
                target = weight[k] * held[side][k] + (1 - weight[k]) * moved
                out[k] = solve_leg(feet[side], out[k], columns, target)
        error = target_com - centre_of_mass(body, out)
        out[:, :3] += error
        shift = out[:, :3] - q[:, :3]
        if np.max(np.abs(error)) < tolerance:
            break
    return out
