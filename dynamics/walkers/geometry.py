"""Planar direction vectors shared by the walker models (slope frame, angles from the normal)."""

from __future__ import annotations

import math

import casadi as ca


def up(angle: ca.SX) -> ca.SX:
    """Unit vector of a segment pointing away from the ground at ``angle`` (ccw from normal)."""
    return ca.vertcat(-ca.sin(angle), ca.cos(angle))


def down(angle: ca.SX) -> ca.SX:
    """Unit vector of a segment pointing towards the ground at ``angle``."""
    return ca.vertcat(ca.sin(angle), -ca.cos(angle))


def forward(angle: ca.SX) -> ca.SX:
    """Unit normal of a segment at ``angle`` pointing forward (+x when the segment is upright)."""
    return ca.vertcat(ca.cos(angle), ca.sin(angle))


def gravity_vector(gravity: float, slope: float) -> tuple[float, float]:
    """Gravity in the slope frame for a slope ``slope`` rad (positive uphill), m/s^2."""
    return (-gravity * math.sin(slope), -gravity * math.cos(slope))
