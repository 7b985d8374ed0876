"""What the interference tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

import math

import numpy as np

from taichi_chaff.physics.interference import (
    factors_bruteforce,
)
from taichi_chaff.physics.launcher import CloudState

R = math.sqrt(0.025 * 0.030 / math.pi)  # equivalent radius of the 25 x 30 mm foil


A_L1 = 1.178  # eq. (40) first branch at q = 1: -1.413 + 2.968 - 1.922 + 0.489 + 1.056


NK = 256  # chaffs of every kernel-test Simulation


DEG = math.pi / 180.0


LINE = np.array([math.cos(30 * DEG), -math.sin(30 * DEG), 0.0])  # j -> k, 30 deg down


BASE = np.array([0.31, 4.07, -0.23])  # position of j (away from cell faces, in the air)


def lens_fraction(u):
    """s / (pi R^2) of eq. (37) for u = (R - l'')/R; full overlap for u <= 0."""
    if u <= 0.0:
        return 1.0
    return 2.0 / math.pi * (math.acos(u) - u * math.sqrt(1.0 - u * u))


def table2_hand(alpha_deg):
    """|d| = R, nv = (cos a, -sin a, 0), both normals (0, 1, 0).

    The angle between d and nv is |a - 30|: r_perp = R sin|a - 30|; R_j = R_k = R sin a;
    l = 2 R sin a - r_perp (eq. 35), l'' = l R / (2 R_j) (eq. 36) so
    u = 1 - l''/R = sin|a - 30| / (2 sin a); a_l(1) = 1.178.
    """
    a = alpha_deg * DEG
    u = math.sin(abs(a - 30 * DEG)) / (2.0 * math.sin(a))
    return 1.0 - A_L1 * lens_fraction(u)


def a_l_printed(q):
    return -0.889 * q * q + 0.896 * q + 0.952


def table3_hand(rho_deg):
    """Flight along the centre line (r_perp = 0), r = 1.11 R, printed branch.

    j is tilted by rho, its attack angle beta = 30 - rho: R_j = R sin(beta); k is
    horizontal: R_k = R sin 30 = R/2. l = R_k + R_j, l'' = l R / (2 R_j):
    u = 1 - (1/2 + sin beta) / (2 sin beta). a_l(1.11) = -0.889 (1.2321) + 0.896 (1.11)
    + 0.952 = 0.851223.
    """
    beta = (30.0 - rho_deg) * DEG
    u = 1.0 - (0.5 + math.sin(beta)) / (2.0 * math.sin(beta))
    return 1.0 - a_l_printed(1.11) * lens_fraction(u)


TABLE2 = {15: (0.539, 0.481), 30: (-0.178, -0.178), 45: (0.095, 0.054), 60: (0.249, 0.203)}


TABLE3 = {15: (0.149, 0.149), 0: (0.149, 0.149), -15: (0.307, 0.281), -30: (0.376, 0.382)}


PAPER_TOL = 0.06  # |hand - paper "calculation results"|: the paper's rows are rounded


def quat_tilt_z(rho_deg):
    """Rotation taking nd = (0, 1, 0) to (sin rho, cos rho, 0): angle -rho about z."""
    h = -0.5 * rho_deg * DEG
    return np.array([0.0, 0.0, math.sin(h), math.cos(h)])


def padded_state(pos, vel, quat, n=NK):
    """The given chaffs first, then grounded ones parked 3 m apart, 200 m away."""
    m = len(pos)
    far = np.stack([200.0 + 3.0 * np.arange(n - m), np.full(n - m, 50.0), np.full(n - m, 90.0)], -1)
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    quats[:m] = quat
    grounded = np.ones(n, np.int32)
    grounded[:m] = 0
    return CloudState(pos=np.concatenate([np.asarray(pos, float), far]),
                      vel=np.concatenate([np.asarray(vel, float), np.zeros((n - m, 3))]),
                      quat=quats, omega=np.zeros((n, 3)), grounded=grounded)


def pair_state(nv, r, rho_deg=0.0, speed=20.0, n=NK):
    """j at BASE tilted by rho, horizontal k at BASE + r LINE, both flying along nv."""
    pos = [BASE, BASE + r * LINE]
    vel = [speed * np.asarray(nv), speed * np.asarray(nv)]
    return padded_state(pos, vel, [quat_tilt_z(rho_deg), quat_tilt_z(0.0)], n)


def oracle(st, sc):
    return factors_bruteforce(st.pos, st.vel, st.triad()[:, :, 1], st.grounded, sc)
