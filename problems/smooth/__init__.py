"""Physically realistic smoothing of 3D pose tracks (thesis ch. 6): `python -m problems.smooth`."""
