"""Contact from recorded motion (thesis ch. 5): contact data of a fitted pose sequence,
the objective, the fit of ground plane and contact law, forces and torques, validation on
the shared files, plots, synthetic scenes and the bouncing ball of thesis 5.2.

``python -m problems.contact`` runs :mod:`problems.contact.estimation`."""
