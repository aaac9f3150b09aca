"""Motion priors of the tracker (thesis 3.3, 4.1.4; SPEC §4): walkers stepped for all
particles at once, the 3D kinematic DOFs conditioned on them (3.17, Table 3.1), and a
plain kinematic prior for comparison."""
