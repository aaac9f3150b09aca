"""The tasks people run, one room (subpackage) each; a task's data flows through its room
one way. Rooms, bottom to top (tests/test_layers.py keeps the imports pointing down):
``common`` (CLI conventions, atomic outputs, HDF5 and figure helpers) < ``mocap`` (motion
and keypoint files, format readers and writers, glitches, the kinematic fit) <
``contact``, ``gaits`` < ``smooth``, ``track``. The modules directly in this package
(``cyclic_gaits``, ``gait_table``, ``contact_validation``, ``bouncing_ball``,
``kinematic_fit``, ``motion``, ``convert``) are thin ``python -m problems.NAME`` entry
points; ``python -m problems.contact`` / ``problems.smooth`` / ``problems.track`` run their
room's ``__main__``.
"""
