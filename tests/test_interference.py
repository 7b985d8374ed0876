"""Aerodynamic interference of sec. 3.2 (eqs. 33-41): NumPy oracle and Taichi stage.

Hand vectors (paper Tables 2 and 3) are derived in the comments below from the
equations, for two parallel chaffs whose centre line runs 30 deg below the
horizontal, the lower one (k) in front of the upper one (j). With everything in
the x-y plane, the flight direction nv, both normals and the offset d lie in that
plane, so:

* the axis nd x nv of eq. (34) is along z while the unit n from the flight line to
  k lies in the plane: cos(phi) = 0 and R_j = R |nd_j . nv| (likewise R_k);
* t = nv x d is along z and nd_k . t = 0: lambda = 1 (eq. 38);
* with u = (R - l'')/R, eq. (37) reads s / (pi R^2) = (2/pi) (acos u - u sqrt(1 - u^2)),
  and s = pi R^2 when u <= 0 (l'' >= R).

Kernel tests share one chaff count so that each (branch, combine, table) variant of
the interference kernel compiles once; small configurations are padded with
grounded chaffs parked far away (grounded chaffs neither feel nor cause
interference).
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from taichi_chaff.physics.interference import (
    distance_factor,
    equivalent_radius,
    factors_bruteforce,
    overlap_area,
)
from taichi_chaff.physics.launcher import CloudState
from taichi_chaff.scenario.load import load_scenario
from taichi_chaff.scenario.schema import Interference

R = math.sqrt(0.025 * 0.030 / math.pi)  # equivalent radius of the 25 x 30 mm foil
A_L1 = 1.178  # eq. (40) first branch at q = 1: -1.413 + 2.968 - 1.922 + 0.489 + 1.056
NK = 256  # chaffs of every kernel-test Simulation
DEG = math.pi / 180.0
LINE = np.array([math.cos(30 * DEG), -math.sin(30 * DEG), 0.0])  # j -> k, 30 deg down
BASE = np.array([0.31, 4.07, -0.23])  # position of j (away from cell faces, in the air)


# ---------------------------------------------------------------- hand values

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
# reads of its own curves; 0.058 is the largest gap (Table 2, 15 deg).


def test_hand_values_match_the_quoted_numbers_and_the_paper():
    a_l = a_l_printed(1.11)
    assert a_l == pytest.approx(0.851223, abs=1e-6)
    for alpha, (quoted, paper) in TABLE2.items():
        assert table2_hand(alpha) == pytest.approx(quoted, abs=1e-3)
        assert abs(table2_hand(alpha) - paper) < PAPER_TOL
    for rho, (quoted, paper) in TABLE3.items():
        assert table3_hand(rho) == pytest.approx(quoted, abs=1e-3)
        assert abs(table3_hand(rho) - paper) < PAPER_TOL


# ---------------------------------------------------------------- states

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


def random_cloud(seed, n=NK, side=0.5, wind=(0.0, 0.0, 0.0)):
    """Dense cloud: n chaffs in a side^3 box, random attitudes and velocities, with
    a few grounded chaffs and one at rest in the air (no airspeed: factor 1)."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-0.5 * side, 0.5 * side, (n, 3)) + [0.2, 3.0, -0.1]
    dirs = rng.standard_normal((n, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    vel = np.asarray(wind) + rng.uniform(5.0, 40.0, (n, 1)) * dirs
    vel[7] = wind  # no airspeed
    quat = rng.standard_normal((n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    grounded = np.zeros(n, np.int32)
    grounded[[3, 50, 51]] = 1
    return CloudState(pos=pos, vel=vel, quat=quat, omega=np.zeros((n, 3)), grounded=grounded)


def oracle(st, sc):
    return factors_bruteforce(st.pos, st.vel, st.triad()[:, :, 1], st.grounded, sc)


# ---------------------------------------------------------------- NumPy oracle

@pytest.mark.parametrize("alpha", sorted(TABLE2))
def test_table2_numpy(alpha):
    nv = np.array([math.cos(alpha * DEG), -math.sin(alpha * DEG), 0.0])
    up = np.array([0.0, 1.0, 0.0])
    s = overlap_area(R * LINE, nv, up, up, R)
    u = math.sin(abs(alpha - 30) * DEG) / (2.0 * math.sin(alpha * DEG))
    assert s[0] / (math.pi * R * R) == pytest.approx(lens_fraction(u), abs=1e-9)
    sc = load_scenario(None, ["chaff.count=2", "interference.combine=strongest"])  # smooth branch
    ax, ay = oracle(pair_state(nv, R, n=2), sc)
    assert ax[0] == pytest.approx(TABLE2[alpha][0], abs=1e-3)
    assert ax[0] == pytest.approx(table2_hand(alpha), abs=1e-9)
    assert abs(ax[0] - TABLE2[alpha][1]) < PAPER_TOL
    assert ax[1] == 1.0  # k is in front: j, behind it, does not count for k
    np.testing.assert_array_equal(ay, ax)  # lift_ratio = 1


@pytest.mark.parametrize("rho", sorted(TABLE3))
def test_table3_numpy(rho):
    sc = load_scenario(None, ["chaff.count=2", "interference.combine=strongest",
                              "interference.distance_branch=printed",
                              "interference.lift_ratio=0.8"])
    ax, ay = oracle(pair_state(LINE, 1.11 * R, rho, n=2), sc)
    assert ax[0] == pytest.approx(TABLE3[rho][0], abs=1e-3)
    assert ax[0] == pytest.approx(table3_hand(rho), abs=1e-9)
    assert abs(ax[0] - TABLE3[rho][1]) < PAPER_TOL
    assert ax[1] == 1.0
    np.testing.assert_allclose(ay, 0.8 * ax, rtol=0, atol=1e-15)  # eq. (41)


def test_overlap_is_the_lens_of_two_equal_discs_face_on():
    # Falling flat (nv = -y, both normals +y): the projected discs are circles of
    # radius R (R_j = R_k = R, l'' = R - d/2) and eq. (37) must be the textbook lens
    # 2 R^2 acos(d / 2R) - (d/2) sqrt(4 R^2 - d^2) for centres d apart; 0 for d >= 2R.
    nv, up = np.array([0.0, -1.0, 0.0]), np.array([0.0, 1.0, 0.0])
    for frac in (0.0, 0.3, 1.0, 1.7, 1.999, 2.0, 2.5):
        d = frac * R
        s = overlap_area([d, -0.4 * R, 0.0], nv, up, up, R)[0]
        lens = 2 * R * R * math.acos(min(d / (2 * R), 1.0)) - 0.5 * d * math.sqrt(max(4 * R * R - d * d, 0))
        assert s == pytest.approx(lens, abs=1e-12 * R * R), frac


def test_lambda_is_the_cosine_of_the_tilt_about_the_line_to_k():
    # Same face-on pair, k tilted by gamma about x (the direction n from the flight
    # line to k): nd_k = (0, cos g, sin g), t = nv x d is along z, nd_k . t/|t| = sin g,
    # so lambda = cos g (eq. 38); the projected extent of k along n stays R (axis
    # nd_k x nv is along x = n: cos phi = 1), so s = cos g * lens(d).
    nv, up = np.array([0.0, -1.0, 0.0]), np.array([0.0, 1.0, 0.0])
    d = 0.8 * R
    lens = 2 * R * R * math.acos(d / (2 * R)) - 0.5 * d * math.sqrt(4 * R * R - d * d)
    for g in (0.0, 20.0, 60.0, 89.0):
        ndk = np.array([0.0, math.cos(g * DEG), math.sin(g * DEG)])
        s = overlap_area([d, -0.4 * R, 0.0], nv, up, ndk, R)[0]
        assert s == pytest.approx(math.cos(g * DEG) * lens, abs=1e-12 * R * R), g


def test_distance_factor_branches():
    q = np.array([0.0, 0.5, 1.0, 1.0 + 1e-12, 5.5, 10.0 - 1e-9, 10.0, 12.0])
    sm = distance_factor(q, 10.0, "smooth")
    pr = distance_factor(q, 10.0, "printed")
    # First branch: a_l(0) = 1.056; a_l(0.5) = -1.413/16 + 2.968/8 - 1.922/4 + 0.489/2
    # + 1.056 = 1.1026875; a_l(1) = 1.178.
    for a in (sm, pr):
        np.testing.assert_allclose(a[:3], [1.056, 1.1026875, 1.178], rtol=0, atol=1e-12)
    # Smooth: continuous at R, 1.178 (1 - 4.5/9)^2 = 0.2945 at 5.5 R, zero at and
    # beyond 10 R, and it tends to 0 there (zero slope: 1.178 (1e-9/9)^2 ~ 1e-20).
    assert sm[3] == pytest.approx(1.178, abs=1e-9)
    assert sm[4] == pytest.approx(0.2945, abs=1e-12)
    assert 0.0 <= sm[5] < 1e-15 and sm[6] == 0.0 and sm[7] == 0.0
    # Printed: jumps at R to -0.889 + 0.896 + 0.952 = 0.959 (documented, not physical),
    # -0.889 (30.25) + 0.896 (5.5) + 0.952 = -21.01225 at 5.5 R, zero beyond 10 R.
    assert pr[3] == pytest.approx(0.959, abs=1e-9)
    assert pr[2] - pr[3] == pytest.approx(0.219, abs=1e-9)
    assert pr[4] == pytest.approx(-21.01225, abs=1e-9)
    assert pr[6] == 0.0 and pr[7] == 0.0


def test_equivalent_radius():
    assert equivalent_radius(0.025, 0.030) == pytest.approx(0.0154510, abs=1e-7)
    assert equivalent_radius(2.0, 2.0 * math.pi) == pytest.approx(2.0, rel=1e-15)


def test_behind_side_by_side_isolated_numpy():
    sc = load_scenario(None, ["chaff.count=2", "interference.combine=sum"])
    down = np.array([0.0, -1.0, 0.0])
    flat = [quat_tilt_z(0.0)] * 2
    # k directly behind j (above it, both falling flat), r = 0.5 R: j is unaffected;
    # k has j in front, full overlap (R_j = R_k = R, l'' = R): 1 - a_l(0.5) = -0.1026875.
    st = padded_state([BASE, BASE + [0.0, 0.5 * R, 0.0]], [10 * down] * 2, flat, n=2)
    ax, _ = oracle(st, sc)
    assert ax[0] == 1.0 and ax[1] == pytest.approx(1.0 - 1.1026875, abs=1e-12)
    # Side by side (d . nv = 0 exactly): neither is in front of the other.
    st = padded_state([BASE, BASE + [0.5 * R, 0.0, 0.0]], [10 * down] * 2, flat, n=2)
    np.testing.assert_array_equal(oracle(st, sc)[0], [1.0, 1.0])
    # Alone.
    st = padded_state([BASE], [10 * down], flat[:1], n=1)
    np.testing.assert_array_equal(oracle(st, sc)[0], [1.0])


def test_cutoff_printed_sum_numpy():
    # Printed branch, "sum": k straight ahead (full overlap) at 9.99 R contributes
    # a_l(9.99) = -0.889 (99.8001) + 0.896 (9.99) + 0.952 = -78.8192489 (a_x' = 79.82,
    # the unphysical printed branch at work); at 10.01 R it is beyond the cutoff.
    sc = load_scenario(None, ["chaff.count=2", "interference.combine=sum",
                              "interference.distance_branch=printed"])
    down = np.array([0.0, -1.0, 0.0])
    for q, want in ((9.99, 1.0 + 78.8192489), (10.01, 1.0)):
        st = padded_state([BASE, BASE - [0.0, q * R, 0.0]], [10 * down] * 2, [quat_tilt_z(0)] * 2, 2)
        assert oracle(st, sc)[0][0] == pytest.approx(want, abs=1e-6), q


def test_combine_rules_two_wakes_numpy():
    # Two chaffs straight ahead of j (full overlap, s = pi R^2) at 2 R and 3 R, smooth
    # branch: a_l(q) = 1.178 (1 - (q - 1)/9)^2, so c = 0.930765... and 0.712592...
    down = np.array([0.0, -1.0, 0.0])
    st = padded_state([BASE, BASE - [0.0, 2 * R, 0.0], BASE - [0.0, 3 * R, 0.0]], [10 * down] * 3,
                      [quat_tilt_z(0.0)] * 3, n=3)
    c2, c3 = 1.178 * (8 / 9) ** 2, 1.178 * (7 / 9) ** 2
    for rule, want in (("strongest", 1 - c2), ("product", (1 - c2) * (1 - c3)),
                       ("sum", -0.178)):
        sc = load_scenario(None, ["chaff.count=3", f"interference.combine={rule}"])
        assert oracle(st, sc)[0][0] == pytest.approx(want, abs=1e-12), rule


# ---------------------------------------------------------------- Taichi stage

class Sims:
    """One Simulation of NK chaffs per interference configuration, built on demand."""

    def __init__(self):
        self.cache = {}

    def get(self, *overrides):
        from taichi_chaff.physics.solver import Simulation

        key = tuple(sorted(overrides))
        if key not in self.cache:
            sc = load_scenario(None, [f"chaff.count={NK}", *overrides])
            self.cache[key] = Simulation(sc)
        return self.cache[key]


@pytest.fixture(scope="module")
def sims():
    return Sims()


def kernel_factors(sim, st):
    sim.set_state(st)
    sim.refresh()
    return sim.read("ax"), sim.read("ay")


SMOOTH_STRONGEST = ("interference.combine=strongest",)
PRINTED_STRONGEST = ("interference.combine=strongest", "interference.distance_branch=printed",
                     "interference.lift_ratio=0.8")
SMOOTH_SUM = ("interference.combine=sum", "interference.overlap_reference=half_disc",
              "atmosphere.wind_m_s=[5.0,0.0,-2.0]")
PRINTED_SUM = ("interference.distance_branch=printed", "interference.combine=sum",
               "interference.min_factor=-0.5")
SMOOTH_PRODUCT = ("interference.combine=product",)


def test_table2_and_table3_kernel(sims):
    sim = sims.get(*SMOOTH_STRONGEST)
    for alpha, (quoted, paper) in TABLE2.items():
        nv = np.array([math.cos(alpha * DEG), -math.sin(alpha * DEG), 0.0])
        ax, ay = kernel_factors(sim, pair_state(nv, R))
        assert ax[0] == pytest.approx(quoted, abs=1e-3), alpha
        assert ax[0] == pytest.approx(table2_hand(alpha), abs=1e-9), alpha
        assert abs(ax[0] - paper) < PAPER_TOL
        np.testing.assert_array_equal(ax[1:], 1.0)  # k in front, padding grounded
        np.testing.assert_array_equal(ay, ax)
    sim = sims.get(*PRINTED_STRONGEST)
    for rho, (quoted, paper) in TABLE3.items():
        ax, ay = kernel_factors(sim, pair_state(LINE, 1.11 * R, rho))
        assert ax[0] == pytest.approx(quoted, abs=1e-3), rho
        assert ax[0] == pytest.approx(table3_hand(rho), abs=1e-9), rho
        assert abs(ax[0] - paper) < PAPER_TOL
        np.testing.assert_array_equal(ax[1:], 1.0)
        np.testing.assert_allclose(ay, 0.8 * ax, rtol=0, atol=1e-15)


def test_behind_side_by_side_isolated_cutoff_kernel(sims):
    down = np.array([0.0, -1.0, 0.0])
    flat = [quat_tilt_z(0.0)] * 2
    sim = sims.get(*SMOOTH_STRONGEST)
    # Hand values as in the NumPy tests above.
    ax, _ = kernel_factors(sim, padded_state([BASE, BASE + [0.0, 0.5 * R, 0.0]], [10 * down] * 2, flat))
    assert ax[0] == 1.0 and ax[1] == pytest.approx(1.0 - 1.1026875, abs=1e-12)
    ax, _ = kernel_factors(sim, padded_state([BASE, BASE + [0.5 * R, 0.0, 0.0]], [10 * down] * 2, flat))
    np.testing.assert_array_equal(ax, 1.0)
    ax, ay = kernel_factors(sim, padded_state([BASE], [10 * down], flat[:1]))
    np.testing.assert_array_equal(ax, 1.0)
    np.testing.assert_array_equal(ay, 1.0)
    sim = sims.get(*PRINTED_SUM)
    for q, want in ((9.99, 1.0 + 78.8192489), (10.01, 1.0)):
        st = padded_state([BASE, BASE - [0.0, q * R, 0.0]], [10 * down] * 2, flat)
        assert kernel_factors(sim, st)[0][0] == pytest.approx(want, abs=1e-6), q


@pytest.mark.parametrize("overrides, min_affected", [
    (SMOOTH_STRONGEST, 50), (PRINTED_STRONGEST, 5), (SMOOTH_SUM, 50), (PRINTED_SUM, 50),
    (SMOOTH_PRODUCT, 50)],
    ids=["smooth-strongest", "printed-strongest", "smooth-sum", "printed-sum", "smooth-product"])
def test_kernel_equals_bruteforce_on_dense_clouds(sims, overrides, min_affected):
    sim = sims.get(*overrides)
    sc = sim.scenario
    worst = 0.0
    for seed in (11, 12):
        st = random_cloud(seed, wind=sc.atmosphere.wind_m_s)
        ax, ay = kernel_factors(sim, st)
        ref_ax, ref_ay = oracle(st, sc)
        worst = max(worst, float(np.abs(ax - ref_ax).max()), float(np.abs(ay - ref_ay).max()))
        np.testing.assert_allclose(ax, ref_ax, rtol=0, atol=1e-6)
        np.testing.assert_allclose(ay, ref_ay, rtol=0, atol=1e-6)
        # A cloud where interference matters (about a third of the 256 chaffs are
        # affected; with the printed branch, "strongest" ignores the many negative
        # contributions beyond 1.66 R, so only a few), the special ones (grounded,
        # no airspeed) at exactly 1.
        assert (np.abs(ref_ax - 1.0) > 1e-3).sum() >= min_affected
        np.testing.assert_array_equal(ax[[3, 7, 50, 51]], 1.0)
    print(f"kernel vs brute force, {'-'.join(overrides) or 'default'}: max |diff| = {worst:.3g}")


def test_product_below_roundoff_is_zero(sims):
    """``interference.zero_below`` (docs/model.md): a column of 4 foils at each of
    q = 2, 2.5, ..., 9.5 radii straight ahead of j, at full overlap, each passing
    1 - c = 1 - 1.178 (1 - (q - 1)/9)^2 (smooth branch). j's product, 3.1e-17, is
    below the default 1.1e-16: kernel and oracle give 0. With zero_below = 0 both give
    the product; the foils further up the column, with fewer wakes ahead, keep theirs."""
    down = np.array([0.0, -1.0, 0.0])
    qs = np.arange(2.0, 10.0, 0.5)
    pos = [BASE] + [BASE - [0.0, q * R, 0.0] for q in qs for _ in range(4)]
    st = padded_state(pos, [10 * down] * len(pos), [quat_tilt_z(0.0)] * len(pos))
    product = np.prod(1.0 - 1.178 * (1.0 - (qs - 1.0) / 9.0) ** 2) ** 4
    floor = Interference().zero_below
    assert 0.0 < product < floor
    exact, _ = kernel_factors(sims.get("interference.zero_below=0.0"), st)
    assert exact[0] == pytest.approx(product, rel=1e-12)
    floored, _ = kernel_factors(sims.get(), st)
    assert floored[0] == 0.0
    kept = exact >= floor
    assert kept[1:].sum() >= 40  # the foils nearer the column's front
    np.testing.assert_array_equal(floored[kept], exact[kept])
    np.testing.assert_array_equal(floored[~kept], 0.0)
    for zero_below, ax in ((0.0, exact), (floor, floored)):
        sc = load_scenario(None, [f"chaff.count={NK}", f"interference.zero_below={zero_below}"])
        np.testing.assert_allclose(oracle(st, sc)[0], ax, rtol=1e-12, atol=0)


def test_near_and_far_wakes_each_count_once(sims):
    """Under ``product`` the scan reads the wakes nearer than NEAR_RADII R first, then
    the others (kernels/interference.py). j has wakes on both sides of that radius
    (offset, tilted, one at it to rounding), each passing 21-75 % of the flow: kernel
    and oracle agree to 1e-12 on the exact product of all, of the near ones and of the
    far ones, so each wake enters once. A stopper (c > 1) among the near or among the
    far wakes gives 0 either way."""
    from taichi_chaff.kernels.interference import NEAR_RADII

    down = np.array([0.0, -1.0, 0.0])
    # (along the flight, across it, in R; tilt in degrees): r = 0.46, 0.42, 0.5, 0.64,
    # 1.3, 1.6, 2.0 and 3.2 R; c = 0.79, 0.35, 0.35, 0.50, 0.25, 0.27, 0.26, 0.27
    wakes = [(0.1, 0.45, 0.0), (0.3, 0.3, 80.0), (0.3, 0.4, 75.0), (0.5, 0.4, 60.0),
             (0.2, 1.3, 10.0), (1.2, 1.1, 30.0), (1.6, 1.2, 5.0), (3.0, 1.0, 0.0)]
    near = [math.hypot(a, b) < NEAR_RADII - 1e-9 for a, b, _ in wakes]
    far = [math.hypot(a, b) > NEAR_RADII + 1e-9 for a, b, _ in wakes]
    assert sum(near) == 2 and sum(far) == 5

    def state(w):
        pos = [BASE] + [BASE + [b * R, -a * R, 0.0] for a, b, _ in w]
        return padded_state(pos, [10 * down] * len(pos),
                            [quat_tilt_z(0.0)] + [quat_tilt_z(t) for *_, t in w])

    sim = sims.get("interference.zero_below=0.0")
    for keep in ([True] * len(wakes), near, far):
        st = state([x for x, k in zip(wakes, keep) if k])
        ax, ref = kernel_factors(sim, st)[0], oracle(st, sim.scenario)[0]
        assert 0.0 < ref[0] < 0.25  # j shielded, not stopped
        np.testing.assert_allclose(ax, ref, rtol=1e-12, atol=0)
    for stopper in ((0.45, 0.0, 0.0), (0.7, 0.0, 0.0)):  # c = 1.10 at 0.45 R, 1.13 at 0.7 R
        st = state(wakes + [stopper])
        ax, ref = kernel_factors(sim, st)[0], oracle(st, sim.scenario)[0]
        assert ax[0] == ref[0] == 0.0, stopper


def test_factors_follow_the_cloud_after_steps(sims):
    # The stage runs on the current positions and normals: after a few steps of a
    # spinning cloud (attitudes change by ~0.1 rad per step) the kernel still equals
    # the brute force evaluated on the state read back from the device.
    sim = sims.get(*SMOOTH_STRONGEST)
    st = random_cloud(16)
    rng = np.random.default_rng(16)
    st.omega = rng.uniform(-2000.0, 2000.0, (NK, 3))
    sim.set_state(st)
    sim.advance(5)
    now = sim.state()
    assert np.max(np.abs(now.triad()[:, :, 1] - st.triad()[:, :, 1])) > 0.05  # really turned
    sim.refresh()
    ref, _ = oracle(now, sim.scenario)
    np.testing.assert_allclose(sim.read("ax"), ref, rtol=0, atol=1e-6)


def test_refresh_schedule_every_step_then_every_k(sims):
    """Factors are refreshed at every step before `every_step_until_s` (the dense
    stack), then every `every_steps` steps: 1 ms at dt 5e-5 s is steps 0-19, then
    steps 24, 32, ..., 96 of 100."""
    sim = sims.get("interference.every_steps=8", "interference.every_step_until_s=0.001",
                   "time.dt_s=5e-5")
    sim.set_state(random_cloud(17))
    sim.steps = 0
    seen = []
    fused = sim._refresh_step
    sim._refresh_step = lambda k: (seen.append(sim.steps), fused(k))
    try:
        sim.advance(60)
        sim.advance(40)  # across calls, the schedule goes on
    finally:
        sim._refresh_step = fused
    assert seen == list(range(20)) + list(range(24, 100, 8))


@pytest.mark.parametrize("overrides", [(), SMOOTH_STRONGEST], ids=["product", "strongest"])
def test_lead_wakes_are_hints_that_change_no_factor(sims, overrides):
    """Each chaff first tries the wake that decided its last factor (``lead_wake``): under
    `product` one whose factor is 0 stops it without a scan, under `strongest` the
    maximum starts from it. Whatever the leads hold (none, the last pass's, random ids,
    j itself among them), the factors are bit for bit the same and match the brute
    force; on the launch stack, where the foils lie 0.2 mm apart, the last pass's leads
    spare most chaffs the scan."""
    from taichi_chaff.physics.launcher import initial_cloud

    sim = sims.get(*overrides)
    wakes, rng = sim.wakes, np.random.default_rng(5)
    for name, st in (("stack", initial_cloud(sim.scenario)), ("dense", random_cloud(11, side=0.2))):
        sim.set_state(st)
        sim.refresh()
        sim.refresh()  # the layout settles on the stack's
        got = {}
        for leads in ("none", "last", "random", "self"):
            if leads == "none":
                wakes.lead.fill(-1)
            elif leads == "random":
                sim.write(wakes.lead, rng.integers(-1, NK, NK).astype(np.int32))
            elif leads == "self":
                sim.write(wakes.lead, np.arange(NK, dtype=np.int32))
            sim.refresh()
            assert sim.grid.run_cells[None] == 5, (name, leads)  # one layout: one order
            got[leads] = sim.read("ax"), wakes.scans[None]
        ref = got["none"][0]
        for leads in ("last", "random", "self"):
            np.testing.assert_array_equal(got[leads][0], ref, err_msg=f"{name}, {leads} leads")
        np.testing.assert_allclose(ref, oracle(st, sim.scenario)[0], rtol=0, atol=1e-6)
        if name == "stack" and not overrides:
            assert np.mean(ref == 0.0) > 0.7  # stopped by a foil in front
            assert got["last"][1] < 0.35 * got["none"][1], got  # ... without a scan


def test_factors_independent_of_table_size(sims):
    st = random_cloud(13)
    ref, _ = kernel_factors(sims.get(*SMOOTH_STRONGEST), st)
    small, _ = kernel_factors(sims.get(*SMOOTH_STRONGEST, "interference.table_size=64"), st)
    assert sims.get(*SMOOTH_STRONGEST).grid.table_size != 64
    # Same contributions, same maximum: bit-identical. (A sum or product of them
    # depends on the visiting order at the rounding level.)
    np.testing.assert_array_equal(small, ref)
    assert np.mean(ref < 0.999) > 0.3


CHILD = r"""
import json, sys
import numpy as np
import taichi as ti
from taichi_chaff.scenario.load import load_scenario
from taichi_chaff.physics.launcher import CloudState
from taichi_chaff.physics.solver import Simulation

threads, src, out, overrides = int(sys.argv[1]) or None, sys.argv[2], sys.argv[3], json.loads(sys.argv[4])
z = np.load(src)
st = CloudState(**{k: z[k] for k in ("pos", "vel", "quat", "omega", "grounded")})
sc = load_scenario(None, [f"chaff.count={len(st.pos)}", *overrides])
sim = Simulation(sc, threads=threads)
sim.set_state(st)
sim.refresh()
np.save(out, np.stack([sim.read("ax"), sim.read("ay")]))
print(json.dumps({"threads": ti.lang.impl.current_cfg().cpu_max_num_threads}))
"""


def factors_in_fresh_interpreters(tmp_path, st, overrides, thread_counts):
    """Run the stage on st in one new interpreter per thread count (side by side)."""
    np.savez(tmp_path / "state.npz", pos=st.pos, vel=st.vel, quat=st.quat, omega=st.omega,
             grounded=st.grounded)
    procs = {k: subprocess.Popen([sys.executable, "-c", CHILD, str(k), str(tmp_path / "state.npz"),
                                  str(tmp_path / f"t{k}.npy"), json.dumps(list(overrides))],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for k in thread_counts}
    got = {}
    for k, p in procs.items():
        out, err = p.communicate(timeout=900)
        assert p.returncode == 0, err[-2000:]
        if k:
            assert json.loads(out.strip().splitlines()[-1])["threads"] == k
        got[k] = np.load(tmp_path / f"t{k}.npy")
    return got


def test_factors_identical_at_one_and_two_threads(tmp_path):
    st = random_cloud(14)
    got = factors_in_fresh_interpreters(tmp_path, st, ["interference.combine=sum"], (1, 2))
    assert np.array_equal(got[1], got[2])
    ref, _ = oracle(st, load_scenario(None, [f"chaff.count={NK}", "interference.combine=sum"]))
    np.testing.assert_allclose(got[1][0], ref, rtol=0, atol=1e-6)  # and they are right


def test_f64_run_matches_bruteforce_to_roundoff(tmp_path):
    # A fresh interpreter, as `taichi-chaff run` starts: in f64 the stage must agree with
    # the f64 brute force to round-off. Bound: each contribution is a few dozen f64
    # operations (relative error ~1e-15) and |c| <= 79 with the printed branch, at
    # most a few dozen contributions: 1e-10 (1 + |a_x'|) leaves a margin of 1000.
    st = random_cloud(12)
    got = factors_in_fresh_interpreters(tmp_path, st, PRINTED_SUM, (0,))[0]
    ref, _ = oracle(st, load_scenario(None, [f"chaff.count={NK}", *PRINTED_SUM]))
    err = np.abs(got[0] - ref) / (1.0 + np.abs(ref))
    assert err.max() < 1e-10, f"max relative difference {err.max():.3g}"


def test_switched_off_factors_stay_one(sims):
    sim = sims.get("interference.enabled=false")
    assert sim.grid is None and sim.wakes is None and not sim.interference
    sim.set_state(random_cloud(15))
    sim.advance(2)
    np.testing.assert_array_equal(sim.read("ax"), 1.0)
    np.testing.assert_array_equal(sim.read("ay"), 1.0)


def test_default_run_is_finite_and_interference_changes_the_extents():
    from taichi_chaff.driver.runner import run

    common = ["chaff.count=200", "time.duration_s=0.05"]
    on = run(None, overrides=common, plots=False)
    off = run(None, overrides=[*common, "interference.enabled=false"], plots=False)
    for res in (on, off):
        for col, v in res.extents.items():
            assert np.all(np.isfinite(v)), col
        assert all(np.all(np.isfinite(s.pos)) and np.all(np.isfinite(s.vel)) for s in res.snapshots)
    # Same launch, so identical at t = 0 ...
    for col in ("x_len", "y_len", "z_len"):
        assert on.extents[col][0] == off.extents[col][0]
    # ... but the stack leaves the tube 0.1 mm apart, chaffs shelter each other from
    # the start, and the spans at 0.05 s differ (by more than 1 %).
    rel = max(abs(on.extents[c][-1] - off.extents[c][-1]) / off.extents[c][-1]
              for c in ("x_len", "y_len", "z_len"))
    assert rel > 0.01
    # With "strongest", a_x' = 1 - max(c, 0) <= 1 for every chaff: drag is never above
    # the isolated value, so the cloud keeps more of the carrier's speed along x.
    assert on.extents["cx"][-1] > off.extents["cx"][-1]


def test_grid_runs_along_the_stack_while_the_cloud_is_dense(sims):
    """The pass switches the grid to the stack's layout (y first, cells of 2 R along it)
    where it scans many candidates per chaff and back where it scans few; the factors
    match the brute force in both."""
    sim = sims.get()
    dense = random_cloud(11, side=0.2)
    sparse = CloudState(**{**vars(dense), "pos": dense.pos * 500.0})
    for st, run_cells in ((sparse, 1), (dense, 5), (sparse, 1)):
        sim.set_state(st)
        sim.refresh()  # the pass that measures the density ...
        ax, _ = kernel_factors(sim, st)  # ... and the one whose layout follows it
        assert sim.grid.run_cells[None] == run_cells
        np.testing.assert_allclose(ax, oracle(st, sim.scenario)[0], rtol=0, atol=1e-6)
    sim.set_state(dense)
    sim.refresh()
    sim.refresh()
    assert sim.grid.run_axis[None] == 1  # axes (y, x, z)
