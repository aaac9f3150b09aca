"""Motion priors of the tracker (thesis 3.3, 4.1.4; SPEC §4): walkers stepped for all
particles at once, the 3D kinematic DOFs conditioned on them (3.17, Table 3.1), and a
plain kinematic prior for comparison.

* ``anthropomorphic.AnthropomorphicPrior`` - AW; default control law "feedback" (controls
  conditioned on the state at heel strike by ``stride_feedback``, so the walkers keep
  walking), "thesis" = (3.15)-(3.16) as printed, Rao-Blackwellised kbar;
* ``kneed.KneedPrior`` - KW; default "feedback" about the committed gait, "thesis" = the
  4.1.4 controls drawn from the committed gait table;
* ``kinematic.KinematicPrior`` - a smooth random walk on the same DOFs.

Each implements ``problems.track.interfaces.MotionPrior`` (``joint_names``, ``fps``,
``step``, ``joints``) plus ``initial(n, rng, ...)``; states are in ``state``. Fall rates of
unobserved particles: ``python -m problems.track.priors.falls``.
"""
