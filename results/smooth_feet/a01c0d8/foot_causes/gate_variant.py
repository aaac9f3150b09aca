"""Variant support gate (measurement only, monkeypatched into problems.smooth.energy by importing this file; solve_case.py ... slowgate): the support term of frame t divided
by 1 + <v^2>/v0^2 with <v^2> averaged over the sole points with weights
softmax(-(K d_k / s + v_k^2 / v0^2)), K = 4 (points within a few mm of the lowest compete): the SLOWEST point near the ground sets the gate (a walk
always has a planted foot: no gating; a flight's soles all swing: gated), instead of the
lowest point alone (which at heel strike is the arriving heel)."""
import casadi as ca
import problems.smooth.energy as energy

K = 4.0


def gated_support_term(heights, speed2, a, s, tau, v0):
    score = -(K * heights.T / s + speed2.T / v0**2)
    share = ca.exp(score - ca.logsumexp(score))
    return energy.support_term(heights, a, s, tau) / (1 + ca.dot(share, speed2.T) / v0**2)


energy.gated_support_term = gated_support_term
