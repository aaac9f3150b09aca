"""Continuous contact with a plane (thesis ch. 5, (5.4)-(5.6); SPEC section 5).

The force on a point ``p`` moving with velocity ``pdot`` near the plane ``n . p = offset``
(``n`` the unit normal pointing out of the ground, ``d = n . p - offset`` the signed
distance, positive above the ground), per unit body mass (m/s^2), is a damped linear
spring switched by two sigmoids::

    h(x) = (1 + tanh x) / 2
    n_c  = -kN (d - rest_shift) - dN (pdot . n)          normal spring + damper
    t_c  = -dT (pdot - (n . pdot) n)                     tangential damper
    f_c  = h(-distance_gain d) h(force_gain n_c) (n_c n + t_c)

with the thesis's constants ``distance_gain = 60`` (1/m), ``force_gain = 5`` and
``rest_shift = 1`` (m). ``h(-60 d)`` switches the force off above the plane (it is 0.5 on
the surface, 0.12 at d = +1.7 cm and 0.0025 at d = +5 cm); ``h(5 n_c)`` stops the ground
from pulling (it is ~0 where the spring and damper would pull the point into the ground).

``rest_shift`` is the printed "- 1" of (5.5). It moves the spring's rest length 1 m above
the surface, so with d in metres the spring pushes with about ``kN`` (per unit mass) at
the surface, ``kN (1 - d)`` below it; together with the distance sigmoid the force at a
resting point is ``~ kN (1 - d) h(-60 d)`` (``kN / 2`` on the surface itself, where
h(0) = 1/2). A point at rest carries its weight (9.81 m/s^2) near
the surface only when kN is well above g: a resting point sits 0.3 mm above the plane with
kN = 20, 1.2 cm below it with kN = 12, and 0.96 m below it with kN = 5. Keeping it a parameter lets a caller use a
conventional spring (``rest_shift = 0``).

Bounds (thesis 5.3.2): kN in [1, 20] (1/s^2, i.e. m/s^2 per metre of (1 - d)),
dN and dT in [0.1, 20] (1/s). Small values make the contact inactive; large values are
implausible at mocap sampling rates.

Two implementations of the same formula: :meth:`ContactLaw.function` (a named casadi
Function over N points, usable with SX, MX and DM arguments) and
:meth:`ContactLaw.numpy` (plain numpy, independent of casadi, for tests and simulation).
The normal is taken as given: callers pass a unit vector.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

KN_BOUNDS = (1.0, 20.0)
"""Bounds of the normal stiffness kN (thesis 5.3.2)."""
DN_BOUNDS = (0.1, 20.0)
"""Bounds of the normal damping dN."""
DT_BOUNDS = (0.1, 20.0)
"""Bounds of the tangential damping dT."""

INPUT_NAMES = ("p", "pdot", "normal", "offset", "kN", "dN", "dT")
OUTPUT_NAMES = ("f",)


def h(x):
    """The sigmoid h(x) = (1 + tanh x) / 2 for casadi (SX, MX, DM) or numpy arguments."""
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        return 0.5 * (1 + ca.tanh(x))
    return 0.5 * (1 + np.tanh(x))


@dataclass(frozen=True)
class ContactLaw:
    """The constants of the contact law (5.4)-(5.5); the defaults are the thesis's.

    distance_gain: slope a of the distance sigmoid h(-a d), 1/m (thesis 60).
    force_gain: slope b of the no-pull sigmoid h(b n_c), per unit of n_c (thesis 5).
    rest_shift: s in n_c = -kN (d - s) - dN pdot.n, metres (thesis 1, the printed "- 1").
    """

    distance_gain: float = 60.0
    force_gain: float = 5.0
    rest_shift: float = 1.0

    def __post_init__(self) -> None:
        for name in ("distance_gain", "force_gain"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"ContactLaw.{name} must be a positive finite number, got {value!r}")
        if not (isinstance(self.rest_shift, (int, float)) and math.isfinite(self.rest_shift)):
            raise ValueError(f"ContactLaw.rest_shift must be a finite number, got {self.rest_shift!r}")

    # -- casadi -----------------------------------------------------------------------
    def expression(self, p, pdot, normal, offset, kN, dN, dT):
        """f_c for casadi matrices: p, pdot 3xN, normal 3x1, scalars -> 3xN (same type).

        Written as f_c = gate (n_c + dT pdot.n) n - gate dT pdot, the same force with the
        tangential projection folded into two scalars per point: a third fewer operations
        in its second derivatives, which the contact estimation evaluates."""
        d = ca.mtimes(normal.T, p) - offset                       # 1xN
        speed_n = ca.mtimes(normal.T, pdot)                        # 1xN
        n_c = -kN * (d - self.rest_shift) - dN * speed_n           # 1xN
        gate = h(-self.distance_gain * d) * h(self.force_gain * n_c)
        return ca.mtimes(normal, gate * (n_c + dT * speed_n)) - ca.repmat(gate * dT, 3, 1) * pdot

    def function(self, n_points: int = 1, kind: type = ca.SX) -> ca.Function:
        """``contact(p[3xN], pdot[3xN], normal[3], offset, kN, dN, dT) -> f[3xN]``.

        Built from ``kind`` symbols (SX by default, fast to evaluate); the Function itself
        accepts SX, MX or DM arguments, so it embeds in either kind of graph.
        """
        if int(n_points) != n_points or n_points < 1:
            raise ValueError(f"n_points must be a positive integer, got {n_points!r}")
        if kind not in (ca.SX, ca.MX):
            raise ValueError("kind must be casadi.SX or casadi.MX")
        p = kind.sym("p", 3, n_points)
        pdot = kind.sym("pdot", 3, n_points)
        normal = kind.sym("normal", 3)
        offset, kN, dN, dT = (kind.sym(name) for name in ("offset", "kN", "dN", "dT"))
        f = self.expression(p, pdot, normal, offset, kN, dN, dT)
        return ca.Function("contact", [p, pdot, normal, offset, kN, dN, dT], [f],
                           list(INPUT_NAMES), list(OUTPUT_NAMES))

    # -- numpy ------------------------------------------------------------------------
    def numpy(self, p, pdot, normal, offset, kN, dN, dT) -> np.ndarray:
        """f_c in plain numpy. ``p`` and ``pdot`` are 3xN (or a 3-vector, giving a
        3-vector); ``normal`` a unit 3-vector; the rest scalars."""
        p = np.asarray(p, dtype=float)
        pdot = np.asarray(pdot, dtype=float)
        single = p.ndim == 1
        p2 = p.reshape(3, -1)
        v2 = pdot.reshape(3, -1)
        n = np.asarray(normal, dtype=float).reshape(3, 1)
        d = (n * p2).sum(axis=0) - offset
        speed_n = (n * v2).sum(axis=0)
        n_c = -kN * (d - self.rest_shift) - dN * speed_n
        t_c = -dT * (v2 - n * speed_n)
        gate = h(-self.distance_gain * d) * h(self.force_gain * n_c)
        f = gate * (n * n_c + t_c)
        return f[:, 0] if single else f


THESIS = ContactLaw()
"""The law with the thesis's constants (60, 5, 1)."""
