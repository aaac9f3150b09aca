"""The 12-part, 23-DOF (+6 root DOF) 3D body of thesis ch. 5 and 6 (SPEC §5).

Modules: :mod:`.params` (``BodyParams``, dimensions), :mod:`.skeleton` (reference pose,
frames, joints and hinge axes, landmarks, contact points), :mod:`.coordinates` (``q``,
``v``, torques), :mod:`.kinematics` (forward kinematics, local velocity chart),
:mod:`.equations` (TMT assembly), :mod:`.model` (``Body3D``: the named Functions).
"""

from dynamics.body3d.model import Body3D
from dynamics.body3d.params import LENGTH_KEYS, BodyParams

__all__ = ["Body3D", "BodyParams", "LENGTH_KEYS"]
