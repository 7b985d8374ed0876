"""Physics checks of the strip-model damping moment, eq. (19) of the paper."""

import time

import numpy as np
import pytest

from taichi_chaff.physics.damping import damping_moment, damping_table, strip_moment

A, B = 0.025, 0.030  # default plate: a along x_b, b along z_b [m]


def brute_force(a, b, wx, wz, n=1500):
    """Independent 2-D midpoint rule of eq. (19) on n x n cells."""
    x = (np.arange(n) + 0.5) / n * a - 0.5 * a
    z = (np.arange(n) + 0.5) / n * b - 0.5 * b
    X, Z = np.meshgrid(x, z)
    g = wz * X - wx * Z
    dA = a * b / n**2
    return 0.5 * np.sum(Z * g * np.abs(g)) * dA, -0.5 * np.sum(X * g * np.abs(g)) * dA


def at_epsilon(eps_deg, w=1.0):
    """(wx, wz) with |w'| = w at angle epsilon' from z_b (theta = pi/2 - epsilon')."""
    theta = np.radians(90.0 - eps_deg)
    return w * np.cos(theta), w * np.sin(theta)


def test_limit_w_along_x():
    # theta = 0: g = -wx z, M_x = -wx^2 a int z^2|z| dz / 2 = -a b^4 / 64.
    mx, mz = strip_moment(A, B, 1.0, 0.0)
    assert mx == pytest.approx(-A * B**4 / 64, rel=1e-9)
    assert mz == 0.0


def test_limit_w_along_z():
    # theta = pi/2: g = wz x, M_z = -wz^2 b int x^2|x| dx / 2 = -b a^4 / 64.
    mx, mz = strip_moment(A, B, 0.0, 1.0)
    assert mz == pytest.approx(-B * A**4 / 64, rel=1e-9)
    assert mx == 0.0


@pytest.mark.parametrize("seed", range(4))
def test_against_brute_force(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0.01, 0.05, 2)
    wx, wz = rng.uniform(-50.0, 50.0, 2)
    got = strip_moment(a, b, wx, wz)
    ref = brute_force(a, b, wx, wz)
    scale = np.hypot(*ref)
    assert np.allclose(got, ref, rtol=1e-4, atol=1e-4 * scale)


@pytest.mark.parametrize("wx, wz", [(1.3, 0.4), (0.2, 2.1), (3.0, 3.0)])
def test_sign_symmetries(wx, wz):
    mx, mz = strip_moment(A, B, wx, wz)
    for sx, sz in [(-1, 1), (1, -1), (-1, -1)]:
        fx, fz = strip_moment(A, B, sx * wx, sz * wz)
        assert fx == pytest.approx(sx * mx, rel=1e-12)
        assert fz == pytest.approx(sz * mz, rel=1e-12)
        # The moment opposes the rotation.
        assert fx * sx * wx + fz * sz * wz < 0.0


def test_homogeneous_degree_two():
    mx, mz = strip_moment(A, B, 0.7, -1.9)
    m2x, m2z = strip_moment(A, B, 1.4, -3.8)
    assert m2x == pytest.approx(4 * mx, rel=1e-12)
    assert m2z == pytest.approx(4 * mz, rel=1e-12)


def test_moment_turns_w_for_unequal_sides():
    # a != b: at theta = 45 deg M is not antiparallel to w', so it rotates w'.
    wx, wz = at_epsilon(45.0)
    mx, mz = strip_moment(A, B, wx, wz)
    cross = mx * wz - mz * wx
    assert abs(cross) > 0.1 * np.hypot(mx, mz)
    # For a square plate symmetry makes it antiparallel.
    sx, sz = strip_moment(B, B, wx, wz)
    assert abs(sx * wz - sz * wx) < 1e-12 * np.hypot(sx, sz)


def test_table_interpolation():
    t0 = time.perf_counter()
    table = damping_table(A, B, 181)
    assert time.perf_counter() - t0 < 0.5
    assert table.shape == (181, 2)
    assert np.all(table >= 0.0)
    rng = np.random.default_rng(7)
    w = rng.normal(scale=20.0, size=(50, 2))
    mx, mz = damping_moment(table, w[:, 0], w[:, 1])
    ref = np.array([strip_moment(A, B, *wi) for wi in w])
    scale = np.hypot(ref[:, 0], ref[:, 1])
    assert np.all(np.abs(mx - ref[:, 0]) <= 1e-3 * scale)
    assert np.all(np.abs(mz - ref[:, 1]) <= 1e-3 * scale)
    zx, zz = damping_moment(table, 0.0, 0.0)
    assert zx == 0.0 and zz == 0.0


# Verified values (units of c rho W^2, a = 25 mm, b = 30 mm): exact Gauss-Legendre
# evaluation, confirmed by Richardson-extrapolated midpoint quadrature.
VERIFIED = {
    0.0: (0.0, -1.8310546875e-10),
    10.0: (-6.065906535983529e-11, -1.8286088569494332e-10),
    45.0: (-2.2635904947916654e-10, -1.668294270833333e-10),
    80.0: (-3.112729416329465e-10, -5.03169525153824e-11),
    90.0: (-3.1640625e-10, 0.0),
}


@pytest.mark.parametrize("eps", sorted(VERIFIED))
def test_verified_values(eps):
    got = strip_moment(A, B, *at_epsilon(eps))
    ref = VERIFIED[eps]
    assert np.allclose(got, ref, rtol=1e-9, atol=1e-9 * np.hypot(*ref))
    assert np.allclose(got, brute_force(A, B, *at_epsilon(eps)), rtol=1e-4,
                       atol=1e-4 * np.hypot(*ref))


def test_quoted_values_match_up_to_a_common_scale():
    # The quoted |M_x|(10 deg) = 0.97e-6, |M_z|(45 deg) = 2.66e-6 and
    # |M_z|(80 deg) = 0.80e-6 are ~1.59e4 times the values above; only their
    # angular dependence (ratios) is reproduced.
    ours = np.array([
        abs(strip_moment(A, B, *at_epsilon(10.0))[0]),
        abs(strip_moment(A, B, *at_epsilon(45.0))[1]),
        abs(strip_moment(A, B, *at_epsilon(80.0))[1]),
    ])
    quoted = np.array([0.97e-6, 2.66e-6, 0.80e-6])
    ratio = quoted / ours
    assert np.allclose(ratio, ratio.mean(), rtol=0.02)
