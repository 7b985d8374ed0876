"""Host-side tests of the subject of tests/integration/test_interference.py."""

import math

import numpy as np
import pytest
from interference_common import (
    BASE,
    DEG,
    LINE,
    PAPER_TOL,
    TABLE2,
    TABLE3,
    R,
    a_l_printed,
    lens_fraction,
    oracle,
    padded_state,
    pair_state,
    quat_tilt_z,
    table2_hand,
    table3_hand,
)

from taichi_chaff.physics.interference import (
    distance_factor,
    equivalent_radius,
    overlap_area,
)
from taichi_chaff.scenario.load import load_scenario


def test_hand_values_match_the_quoted_numbers_and_the_paper():
    a_l = a_l_printed(1.11)
    assert a_l == pytest.approx(0.851223, abs=1e-6)
    for alpha, (quoted, paper) in TABLE2.items():
        assert table2_hand(alpha) == pytest.approx(quoted, abs=1e-3)
        assert abs(table2_hand(alpha) - paper) < PAPER_TOL
    for rho, (quoted, paper) in TABLE3.items():
        assert table3_hand(rho) == pytest.approx(quoted, abs=1e-3)
        assert abs(table3_hand(rho) - paper) < PAPER_TOL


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
