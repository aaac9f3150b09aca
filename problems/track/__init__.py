"""Tracking people in video or 2D keypoints with a physics prior (thesis ch. 3.4, 4.2): `python -m problems.track`."""
