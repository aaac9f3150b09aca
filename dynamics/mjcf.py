"""MuJoCo MJCF export of :class:`dynamics.body3d.Body3D`.

The model has the same tree, joint positions, hinge axes, masses, CM offsets and full
inertia tensors (``fullinertia``, written with 17 significant digits) as the Body3D it is
made from, so MuJoCo's dynamics of it are an independent check of the TMT equations
(tests/test_body3d.py). Bodies, joints and sites carry the Body3D names: bodies are the
segment names, joints ``root`` (free), the ball joints and the hinges, sites the landmark
and contact-point names. Ordering of MuJoCo's ``qpos``/``qvel`` differs from Body3D's
``q``/``v``: map by joint name (``model.jnt_qposadr``/``jnt_dofadr``). The conventions
agree: free joint ``qvel`` = world linear velocity of the pelvis origin and pelvis-frame
angular velocity, ball joint ``qvel`` = child-frame angular velocity, quaternions
(w, x, y, z) child-to-parent.

Nothing but inertia and kinematics is modelled: no armature, damping, friction loss,
stiffness, joint limits, actuators or contacts (geoms are visual only, ``contype = 0``,
``conaffinity = 0``, no mass: ``inertiafromgeom = false``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

from dynamics.gravity import STANDARD_GRAVITY

if TYPE_CHECKING:
    from dynamics.body3d import Body3D


def _num(x: float) -> str:
    return f"{float(x):.17g}"


def _nums(xs: Sequence[float]) -> str:
    return " ".join(_num(x) for x in xs)


def _bones(body: Body3D, segment: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """Line segments (segment frame) drawn as capsules: to each child joint and to the
    segment's own landmarks."""
    sk = body.skeleton
    ends = [s.anchor for s in sk.segments if s.parent == segment]
    ends += [p.position for p in sk.landmarks if p.segment == segment]
    origin = np.zeros(3)
    return [(origin, e) for e in ends if np.linalg.norm(e) > 1e-9]


def to_mjcf(body: Body3D, gravity: Sequence[float] = (0.0, 0.0, -STANDARD_GRAVITY), timestep: float = 0.001) -> str:
    """MJCF text of ``body`` (see the module docstring); ``gravity`` in m/s^2."""
    sk = body.skeleton
    children: dict[str | None, list] = {}
    for seg in sk.segments:
        children.setdefault(seg.parent, []).append(seg)
    lines = [
        f"<mujoco model={quoteattr('body3d')}>",
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option gravity="{_nums(gravity)}" timestep="{_num(timestep)}">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <default>",
        '    <joint armature="0" damping="0" frictionloss="0" stiffness="0"/>',
        '    <geom contype="0" conaffinity="0" type="capsule" size="0.02" rgba="0.7 0.7 0.8 1"/>',
        '    <site size="0.01" rgba="1 0.3 0.3 1"/>',
        "  </default>",
        "  <worldbody>",
    ]

    def emit(seg, indent: str) -> None:
        lines.append(f"{indent}<body name={quoteattr(seg.name)} pos=\"{_nums(seg.anchor)}\">")
        inner = indent + "  "
        for joint in seg.joints:
            if joint.kind == "free":
                lines.append(f"{inner}<freejoint name={quoteattr(joint.name)}/>")
            elif joint.kind == "ball":
                lines.append(f'{inner}<joint name={quoteattr(joint.name)} type="ball" pos="0 0 0"/>')
            else:
                lines.append(
                    f'{inner}<joint name={quoteattr(joint.name)} type="hinge" pos="0 0 0" axis="{_nums(joint.axis)}"/>'
                )
        mp = seg.mass
        inertia = mp.inertia
        full = (inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2])
        lines.append(
            f'{inner}<inertial pos="{_nums(mp.com)}" mass="{_num(mp.mass)}" fullinertia="{_nums(full)}"/>'
        )
        for a, b in _bones(body, seg.name):
            lines.append(f'{inner}<geom fromto="{_nums(np.concatenate([a, b]))}"/>')
        for point in sk.landmarks + sk.contact_points:
            if point.segment == seg.name:
                lines.append(f'{inner}<site name={quoteattr(point.name)} pos="{_nums(point.position)}"/>')
        for child in children.get(seg.name, []):
            emit(child, inner)
        lines.append(f"{indent}</body>")

    for root in children[None]:
        emit(root, "    ")
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)
