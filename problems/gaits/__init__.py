"""Cyclic gaits of the planar walkers: the search for one gait, its judge and file, gait
tables over speed, step length and slope with their report, plots and stick figures."""
