"""Standard deviations of the estimated plane and contact law (Laplace), and the fall-back
on the file's ``up`` when the clip does not determine the plane.

Laplace. Read the objective as a Gaussian likelihood: the 6 T weighted root-wrench
components r are independent with variance sigma^2, so -log L = T J / (2 sigma^2) with J
the mean squared root wrench (``problems.contact.objective``). At the optimum the
covariance of theta is the inverse Hessian of -log L::

    C = (2 sigma^2 / T) H^-1,   H = d^2 J / d theta^2 (exact, casadi),
    sigma^2 = T J / (6 T - p)   (the residual variance, p free parameters).

Correlated residuals. The poses are smoothed (6 Hz) and sampled at 30-120 Hz, so the
root-wrench residuals of real motion are strongly correlated from frame to frame and the
6 T components are far fewer independent observations. The covariance is multiplied by
the AR(1) variance inflation kappa = (1 + rho) / (1 - rho), rho the lag-1 autocorrelation
of the residuals pooled over the six components and the consecutive frame pairs (clipped
to [0, 0.98]): kappa = 1 for independent residuals, and conservative (too large) when
the parameters' sensitivities vary faster than the residuals. Checked against replicas
with independent and with AR(1) noise (tests/contact/test_contact_uncertainty.py).

Parameters at a bound (e.g. dT at its lower bound 0.1 on the walks) are not free: their
standard deviation is reported as NaN and they are held fixed. With the impulse-momentum
constraint (``problems.contact.fit``) the covariance is that of the constrained
estimate, C = (2 sigma^2 / T) Z (Z' H_L Z)^-1 Z', Z a basis of the directions the
constraint leaves free and H_L the Hessian of the Lagrangian J + lambda gap (J's own
Hessian need not be positive definite at a constrained optimum).

Undetermined plane. When the tilt's standard deviation exceeds ``TILT_STD_MAX_DEG`` (or
the Hessian is singular in the tilts) the law's fit does not determine the plane: few
contact frames, contact points on a line, or forces the law cannot follow (a jump's
resting feet under a changing push). The estimate is then repeated with a Gaussian prior
on the tilt, i.e. ``tilt_penalty = kappa sigma^2 / (T s^2)`` times the squared distance of
the tilt angles from the prior's centre added to J, and the result says so
(``plane_prior``, ``prior_centre``):

* centred on the plane of the resting support points (``problems.contact.support_plane``,
  a fit to the points that carry the body, independent of the law) with s its tilt std
  (at least ``PRIOR_FLOOR_DEG``), when that plane is determined and tilted from ``up`` by
  more than ``SUPPORT_SYSTEMATIC_DEG``;
* otherwise centred on the file's ``up`` with s = ``TILT_PRIOR_DEG`` (the accuracy of a
  level lab floor and a mocap calibration; the thesis's ground angle errors are
  -0.06 +- 1.1 deg): either the clip has too few resting contact frames to tell the
  ground's tilt (``prior_reason`` "undetermined"), or the support plane is level within
  its systematic error ("level"): the fitted soles of the two feet need not rest at the
  same height (the DeepMimic jump's feet sit between -1.8 and +4 cm in stance), which
  tilts the support plane of the level shared jump by 2.1 deg and of the OpenSim walk by
  1.3 deg (``support_plane`` in ``results/contact/validation.json``; the level built run's
  by 2.3 deg, ``results/contact/support_plane_study.json``), well beyond its
  statistical std (0.4-0.5 deg); a slope below that cannot be told from a level floor.
  The tilt is a roll across the direction of motion (tilt errors a -2.01 / b +0.47 deg on
  the jump, the right foot's support points 16 mm above the ground and the left's 7 mm;
  a -1.32 / b -0.07 deg on the walk). It is the source's own feet (``file_feet`` of
  ``support_plane_study``): the DeepMimic jump's foot boxes rest rolled to the same side,
  the left by 1.4-5.6 deg and the right by 5.1-10.3 deg, the right one pitched 7.5-12.5 deg
  toe-up (their heel, toe and ball points span the box's mid-plane, the ankle lies in it),
  and the fit reproduces them within 1-3 mm; the DeepMimic walk's feet roll mirror-wise
  (left -5.9..+1.4, right -1.4..+5.9 deg) and its support plane is level within 0.01 deg. Other choices of sole points (foot midlines,
  toe tips, the lowest point per foot, one point per stance:
  ``python -m problems.contact.support_plane_study``) give 0.9-2.9 deg on the jump and
  0.65-1.81 deg on the walk. Two alternatives to the gate, measured by
  ``python -m problems.contact.prior_study`` (``results/contact/prior_study.json``): a
  height offset per foot estimated with the plane (prior std 2-20 mm) makes the plane
  worse (jump 3.6-5.6 deg, OpenSim walk 3.9-4.8 deg: the plane then follows each foot's
  own rolled sole); one Gaussian prior, the product of the prior on ``up`` (std s) and the
  support plane (its std and a 2.1 deg systematic), cannot meet both the level jump's 1 deg
  and the tilted built jumps' 3 deg: s = 1, 2, 3 deg give 0.45 / 6.52 / 3.92,
  1.07 / 2.81 / 1.67 and 1.44 / 1.62 / 0.96 deg on the jump / 8 deg / -5 deg clips
  (the gate: 0.13 / 0.84 / 1.36 deg); so the gate stays at 3 deg. On a slope the
  support plane needs the feet's rest geometry measured against the ground, not ``up``
  (``problems.contact.rest_ground``, done by ``problems.contact.estimation.run``): the
  -5 deg built jump's support plane is then 6.05 deg from up (1.32 deg off the truth).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from dynamics.contact import ContactLaw
from problems.contact.data import ContactData, tilt_angles
from problems.contact.fit import Estimate, estimate, penalised_objective, root_wrenches, theta_bounds
from problems.contact.objective import THETA_NAMES, impulse_gap, objective_value, wrench_scale
from problems.contact.support_plane import PRIOR_FLOOR_DEG, support_plane

TILT_STD_MAX_DEG = 1.0
"""deg: a plane whose tilt is less certain than this is undetermined by the clip."""
TILT_PRIOR_DEG = 1.0
"""deg: standard deviation of the prior on the tilt about the file's ``up``."""
SUPPORT_SYSTEMATIC_DEG = 3.0
"""deg: a support plane tilted less than this from ``up`` is taken as a level floor (module docstring)."""
AT_BOUND = 1e-6
"""A parameter within this fraction of its range from a bound counts as at the bound."""


@dataclass(frozen=True)
class Uncertainty:
    """Laplace standard deviations of theta (``THETA_NAMES``: rad, rad, m, 1/s^2, 1/s, 1/s;
    NaN at a bound), which parameters sit at a bound, the residual variance sigma^2 (N^2),
    the tilt's standard deviation (deg, the larger of the two axes), whether the plane
    came from the prior on ``up``, and the residuals' lag-1 autocorrelation and variance
    inflation kappa."""

    std: np.ndarray
    at_bound: np.ndarray
    residual_variance: float
    tilt_std_deg: float
    plane_prior: bool
    residual_autocorrelation: float = 0.0
    correlation_factor: float = 1.0
    free_tilt_std_deg: float = math.nan  # with the prior: the tilt std (deg) of the estimate without it
    prior_centre: str = ""  # with the prior: "support" (resting support points) or "up" (the file's up)
    prior_reason: str = ""  # with the prior on up: "undetermined" (support plane too) or "level" (support plane level)
    prior_std_deg: float = math.nan  # with the prior: its standard deviation (deg)
    support: dict | None = None  # problems.contact.support_plane.SupportPlane.as_dict(), when computed

    def as_dict(self) -> dict:
        """JSON-ready numbers (None where a std is undefined: at a bound, or infinite)."""
        def number(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {**{f"{name}_std": number(s) for name, s in zip(THETA_NAMES, self.std)},
                "tilt_std_deg": number(self.tilt_std_deg), "residual_variance": self.residual_variance,
                "plane_prior": self.plane_prior, "at_bound": [n for n, b in zip(THETA_NAMES, self.at_bound) if b],
                "residual_autocorrelation": self.residual_autocorrelation, "correlation_factor": self.correlation_factor,
                "free_tilt_std_deg": number(self.free_tilt_std_deg), "prior_centre": self.prior_centre,
                "prior_std_deg": number(self.prior_std_deg), "prior_reason": self.prior_reason,
                "support_plane": self.support}


RHO_MAX = 0.98
"""Upper clip of the residuals' lag-1 autocorrelation (kappa at most 99)."""


def residual_autocorrelation(data: ContactData, theta: np.ndarray, law: ContactLaw = ContactLaw()) -> float:
    """Lag-1 autocorrelation of the weighted root-wrench residuals at ``theta``, pooled over
    the six components and the pairs of consecutive frames (frames left out, e.g. pose
    jumps, break the pairs), clipped to [0, ``RHO_MAX``]."""
    r = root_wrenches(data, theta, law) * wrench_scale()
    r = r - r.mean(axis=0)
    dt = np.diff(data.t)
    pairs = np.flatnonzero(dt < 1.5 * np.min(dt)) if len(dt) else np.zeros(0, int)
    if len(pairs) == 0:
        return 0.0
    rho = float(np.sum(r[pairs] * r[pairs + 1]) / np.sum(r ** 2))
    return float(np.clip(rho, 0.0, RHO_MAX))


def _null_space(rows: np.ndarray) -> np.ndarray:
    """Orthonormal basis (n, n - rank) of the vectors orthogonal to the rows of ``rows``."""
    if rows.shape[0] == 0:
        return np.eye(rows.shape[1])
    _, s, vt = np.linalg.svd(rows)
    rank = int(np.sum(s > 1e-12 * max(s.max(), 1e-300)))
    return vt[rank:].T


def laplace(data: ContactData, estimate: Estimate, law: ContactLaw = ContactLaw(),
            plane_prior: bool = False) -> Uncertainty:
    """Laplace standard deviations of ``estimate.theta`` (module docstring)."""
    theta = np.asarray(estimate.theta, float)
    lower, upper = theta_bounds(data)
    at_bound = np.minimum(theta - lower, upper - theta) <= AT_BOUND * (upper - lower)
    free = np.flatnonzero(~at_bound)
    value = penalised_objective(data, law, estimate.tilt_penalty, estimate.tilt_centre)
    symbol = ca.MX.sym("theta", len(THETA_NAMES))
    hessian = np.asarray(ca.Function("h", [symbol], [ca.hessian(value(symbol), symbol)[0]])(theta))
    n_frames = data.n_frames
    residual_mean = float(objective_value(data, law)(theta))
    sigma2 = n_frames * residual_mean / max(6 * n_frames - len(free), 1)
    rows = np.zeros((0, len(free)))
    if estimate.impulse:
        # on the constraint's surface the curvature is that of the Lagrangian J + lambda gap,
        # lambda from the stationarity of the free parameters (grad J + lambda grad gap = 0)
        gap = impulse_gap(data, law)(symbol)
        derivatives = ca.Function("d", [symbol], [ca.jacobian(value(symbol), symbol), ca.jacobian(gap, symbol),
                                                  ca.hessian(gap, symbol)[0]])
        grad_value, grad_gap, hess_gap = (np.asarray(x) for x in derivatives(theta))
        rows = grad_gap[:, free]
        multiplier = -float(rows[0] @ grad_value[0, free]) / float(rows[0] @ rows[0])
        hessian = hessian + multiplier * hess_gap
    rho = residual_autocorrelation(data, theta, law)
    kappa = (1.0 + rho) / (1.0 - rho)
    z = _null_space(rows)
    reduced = z.T @ hessian[np.ix_(free, free)] @ z
    std = np.full(len(THETA_NAMES), np.nan)
    eigenvalues = np.linalg.eigvalsh(reduced) if reduced.size else np.zeros(0)
    if reduced.size and eigenvalues.min() > 1e-12 * max(abs(eigenvalues).max(), 1e-300):
        covariance = (2.0 * kappa * sigma2 / n_frames) * z @ np.linalg.inv(reduced) @ z.T
        std[free] = np.sqrt(np.maximum(np.diag(covariance), 0.0))
        tilt_std = math.inf if at_bound[:2].any() else float(np.degrees(np.max(std[:2])))
    else:
        tilt_std = math.inf
    return Uncertainty(std, at_bound, sigma2, tilt_std, plane_prior, rho, kappa)


def tilt_penalty(uncertainty: Uncertainty, n_frames: int, prior_deg: float = TILT_PRIOR_DEG) -> float:
    """Coefficient of |(a, b) - centre|^2 in J for a Gaussian prior of ``prior_deg`` on the tilt:
    -log prior = |(a, b) - centre|^2 / (2 s^2) in the units of -log L = T J / (2 kappa sigma^2)."""
    variance = uncertainty.correlation_factor * uncertainty.residual_variance
    return variance / (n_frames * math.radians(prior_deg) ** 2)


def determined(uncertainty: Uncertainty) -> bool:
    """Whether the clip determines the plane's tilt (``TILT_STD_MAX_DEG``)."""
    return uncertainty.tilt_std_deg <= TILT_STD_MAX_DEG


def estimate_with_uncertainty(data: ContactData, solver: str = "ipopt", law: ContactLaw = ContactLaw(),
                              impulse: bool = False) -> tuple[Estimate, Uncertainty]:
    """``problems.contact.fit.estimate`` and its Laplace standard deviations; when they leave
    the tilt undetermined, the estimate again with the prior on ``up`` (module docstring)."""
    est = estimate(data, solver, law=law, impulse=impulse)
    spread = laplace(data, est, law)
    if determined(spread):
        return est, spread
    support = support_plane(data, TILT_STD_MAX_DEG)
    up = np.asarray(data.up, float) / np.linalg.norm(data.up)
    tilted = math.degrees(math.acos(min(1.0, float(support.normal @ up)))) > SUPPORT_SYSTEMATIC_DEG
    if support.determined and tilted:
        centre, prior_deg, source, reason = (tilt_angles(support.normal, data.up), max(support.tilt_std_deg, PRIOR_FLOOR_DEG),
                                             "support", "")
    else:
        centre, prior_deg, source, reason = (0.0, 0.0), TILT_PRIOR_DEG, "up", "level" if support.determined else "undetermined"
    est = estimate(data, solver, law=law, impulse=impulse, tilt_penalty=tilt_penalty(spread, data.n_frames, prior_deg),
                   tilt_centre=centre)
    return est, dataclasses.replace(laplace(data, est, law, plane_prior=True), free_tilt_std_deg=spread.tilt_std_deg,
                                    prior_centre=source, prior_std_deg=prior_deg, prior_reason=reason,
                                    support=support.as_dict())
