"""Initial cloud of sec. 4: the triad of eqs. (3)-(5), seeds, stack, launch
velocities, chaff mass and the plate inertia of eq. (15)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from taichi_chaff.physics.launcher import initial_cloud, triad_from_angles
from taichi_chaff.physics.solver import plate_inertia

from helpers import scenario

HALF_PI = 0.5 * math.pi


def edge_and_random_angles(n=2000, seed=7):
    """Random pitch in [-90, 90] deg, yaw and roll in [-180, 180] deg, plus every
    combination of the edges 0, +-90 deg (and +-180 deg for yaw and roll)."""
    rng = np.random.default_rng(seed)
    pitch = rng.uniform(-HALF_PI, HALF_PI, n)
    yaw = rng.uniform(-math.pi, math.pi, n)
    roll = rng.uniform(-math.pi, math.pi, n)
    edges_p = [-HALF_PI, 0.0, HALF_PI]
    edges_yr = [-math.pi, -HALF_PI, 0.0, HALF_PI, math.pi]
    grid = np.array([(p, y, r) for p in edges_p for y in edges_yr for r in edges_yr]).T
    return (np.concatenate([pitch, grid[0]]), np.concatenate([yaw, grid[1]]),
            np.concatenate([roll, grid[2]]))


def test_triad_orthonormal_right_handed():
    R = triad_from_angles(*edge_and_random_angles())
    nl, nd, nh = R[:, :, 0], R[:, :, 1], R[:, :, 2]
    gram = np.einsum("nki,nkj->nij", R, R)
    assert np.max(np.abs(gram - np.eye(3))) < 1e-12
    assert np.max(np.abs(np.cross(nl, nd) - nh)) < 1e-12
    assert np.max(np.abs(np.linalg.det(R) - 1.0)) < 1e-12


def test_triad_matches_component_formulas():
    """Eqs. (3)-(5), written out component by component in scalar arithmetic."""
    pitch, yaw, roll = edge_and_random_angles(n=300, seed=3)
    R = triad_from_angles(pitch, yaw, roll)
    for k in range(len(pitch)):
        th, ps, ga = float(pitch[k]), float(yaw[k]), float(roll[k])
        ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ps), math.sin(ps)
        cg, sg = math.cos(ga), math.sin(ga)
        nl = (cp * ct, st, -sp * ct)
        nd = (-st * cp * cg + sp * sg, ct * cg, st * sp * cg + cp * sg)
        nh = (st * cp * sg + sp * cg, -ct * sg, -st * sp * sg + cp * cg)
        np.testing.assert_allclose(R[k], np.array([nl, nd, nh]).T, rtol=0, atol=1e-14)


def test_triad_is_yaw_pitch_roll_composition():
    """Geometric reading of eqs. (3)-(5): R = Ry(track) Rz(pitch) Rx(roll), i.e. the
    body is rolled about x_b, pitched about z and turned about the vertical y."""
    pitch, yaw, roll = edge_and_random_angles(n=500, seed=5)
    R = triad_from_angles(pitch, yaw, roll)
    comp = (Rotation.from_rotvec(yaw[:, None] * [0, 1, 0])
            * Rotation.from_rotvec(pitch[:, None] * [0, 0, 1])
            * Rotation.from_rotvec(roll[:, None] * [1, 0, 0])).as_matrix()
    assert np.max(np.abs(R - comp)) < 1e-12
    # Zero angles: body axes are the ground axes (nl = x, nd = y up, nh = z).
    assert np.array_equal(triad_from_angles(np.zeros(1), np.zeros(1), np.zeros(1))[0], np.eye(3))


@pytest.mark.parametrize("angles_deg", [(0.0, 0.0, 0.0), (30.0, -45.0, 60.0), (90.0, 10.0, -20.0),
                                        (-90.0, -90.0, 90.0), (12.5, 170.0, -135.0)])
def test_fixed_attitude_quaternion_reproduces_triad(angles_deg):
    p, y, r = angles_deg
    sc = scenario("chaff.count=5", "launcher.attitude.distribution=fixed",
                  f"launcher.attitude.pitch_deg=[{p}, {p}]",
                  f"launcher.attitude.yaw_deg=[{y}, {y}]",
                  f"launcher.attitude.roll_deg=[{r}, {r}]")
    cloud = initial_cloud(sc)
    assert np.max(np.abs(np.linalg.norm(cloud.quat, axis=1) - 1.0)) < 1e-14
    want = triad_from_angles(*(np.full(5, math.radians(v)) for v in (p, y, r)))
    assert np.max(np.abs(cloud.triad() - want)) < 1e-12


def test_uniform_attitudes_are_eq3_triads_in_range():
    """Angles recovered from the quaternions lie in the requested ranges, the triad
    rebuilt from them is the quaternion's, and they are spread uniformly."""
    lo_hi = {"pitch": (10.0, 40.0), "yaw": (-60.0, -20.0), "roll": (5.0, 85.0)}
    n = 20000
    sc = scenario(f"chaff.count={n}",
                  *(f"launcher.attitude.{k}_deg=[{lo}, {hi}]" for k, (lo, hi) in lo_hi.items()))
    R = initial_cloud(sc).triad()
    nl, nd, nh = R[:, :, 0], R[:, :, 1], R[:, :, 2]
    pitch = np.arcsin(nl[:, 1])  # nl_y = sin(pitch)
    yaw = np.arctan2(-nl[:, 2], nl[:, 0])  # cos(pitch) > 0 here
    roll = np.arctan2(-nh[:, 1], nd[:, 1])  # nd_y = cos p cos r, nh_y = -cos p sin r
    assert np.max(np.abs(triad_from_angles(pitch, yaw, roll) - R)) < 1e-12
    for name, ang in (("pitch", pitch), ("yaw", yaw), ("roll", roll)):
        lo, hi = lo_hi[name]
        deg = np.degrees(ang)
        assert deg.min() >= lo - 1e-9 and deg.max() <= hi + 1e-9, name
        # Uniform on [lo, hi]: mean (lo+hi)/2, sd (hi-lo)/sqrt(12); 5 standard errors.
        sd = (hi - lo) / math.sqrt(12.0)
        assert abs(deg.mean() - 0.5 * (lo + hi)) < 5 * sd / math.sqrt(n), name
        # sd of the sample sd of a uniform: sd / sqrt(5 n) (fourth moment 9 sd^4 / 5).
        assert abs(deg.std() - sd) < 5 * sd / math.sqrt(5.0 * n), name


def test_seed_determines_cloud():
    random = ("launcher.omega_dispersion_rad_s=50", "launcher.speed_dispersion_m_s=1")
    a = initial_cloud(scenario("chaff.count=300", "seed=42", *random))
    b = initial_cloud(scenario("chaff.count=300", "seed=42", *random))
    c = initial_cloud(scenario("chaff.count=300", "seed=43", *random))
    for name in ("pos", "vel", "quat", "omega", "grounded"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for name in ("vel", "quat", "omega"):  # the random parts
        assert not np.any(np.all(getattr(a, name) == getattr(c, name), axis=1)), name


def test_stack_along_launch_direction():
    d = np.array([1.0, 2.0, -2.0]) / 3.0
    sc = scenario("chaff.count=400", "launcher.position_m=[3.0, 7.0, -1.0]",
                  "launcher.direction=[1.0, 2.0, -2.0]", "launcher.stack_spacing_m=2.0e-3")
    pos = initial_cloud(sc).pos
    rel = pos - np.array([3.0, 7.0, -1.0])
    along = rel @ d
    across = rel - along[:, None] * d
    assert np.max(np.abs(across)) < 1e-12
    s = np.sort(along)
    assert s[0] == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(np.diff(s), 2.0e-3, rtol=0, atol=1e-12)


@pytest.mark.parametrize("direction", [[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 2.0, -2.0],
                                       [0.0, 1.0, 0.0]])
def test_tube_frame_turns_the_attitudes_with_the_tube(direction):
    """frame = tube: the ground-frame triads of the same angles, turned by the shortest
    rotation taking y onto the tube axis; zero angles put nd along the tube."""
    d = np.asarray(direction) / np.linalg.norm(direction)
    common = ("chaff.count=500", f"launcher.direction={direction}")
    tube = initial_cloud(scenario(*common)).triad()
    ground = initial_cloud(scenario(*common, "launcher.attitude.frame=ground")).triad()
    axis = np.cross([0.0, 1.0, 0.0], d)
    if np.linalg.norm(axis) < 1e-12:  # along +-y: identity, or half a turn about x
        turn = np.diag([1.0, 1.0, 1.0] if d[1] > 0 else [1.0, -1.0, -1.0])
    else:  # Rodrigues: angle acos(d_y) about y x d
        k = axis / np.linalg.norm(axis)
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        turn = np.eye(3) + np.linalg.norm(axis) * K + (1 - d[1]) * K @ K
    np.testing.assert_allclose(tube, turn @ ground, rtol=0, atol=1e-12)
    zero = initial_cloud(scenario(*common, "launcher.attitude.distribution=fixed",
                                  "launcher.attitude.pitch_deg=[0, 0]", "launcher.attitude.yaw_deg=[0, 0]",
                                  "launcher.attitude.roll_deg=[0, 0]")).triad()
    np.testing.assert_allclose(zero[:, :, 1], np.broadcast_to(d, (500, 3)), rtol=0, atol=1e-12)


def test_launch_speed_statistics_and_carrier_velocity():
    n = 20000
    alt, dT, mach = 3000.0, 10.0, 0.65
    sc = scenario(f"chaff.count={n}", f"atmosphere.altitude_m={alt}",
                  f"atmosphere.temperature_offset_k={dT}", f"carrier.mach={mach}",
                  "carrier.direction=[3.0, 0.0, 4.0]", "launcher.direction=[0.0, 1.0, 0.0]",
                  "launcher.speed_m_s=31.0", "launcher.speed_dispersion_m_s=2.5")
    vel = initial_cloud(sc).vel
    # ISA (ICAO Doc 7488/3): T = 288.15 K - 6.5 K/km h + dT, a = sqrt(1.4 R T).
    sound = math.sqrt(1.4 * 287.05287 * (288.15 - 0.0065 * alt + dT))
    carrier = mach * sound * np.array([0.6, 0.0, 0.8])
    # Carrier direction is normal to the launch direction here: x, z are the carrier's.
    np.testing.assert_allclose(vel[:, [0, 2]], np.broadcast_to(carrier[[0, 2]], (n, 2)),
                               rtol=1e-12)
    speed = vel[:, 1]
    se_mean = 2.5 / math.sqrt(n)
    se_sd = 2.5 / math.sqrt(2 * n)  # standard error of a normal sample's sd
    assert abs(speed.mean() - 31.0) < 4 * se_mean
    assert abs(speed.std(ddof=1) - 2.5) < 4 * se_sd
    # Normal, not just the right two moments: the fraction within one sd is 68.27 %.
    frac = np.mean(np.abs(speed - 31.0) < 2.5)
    assert abs(frac - 0.682689) < 4 * math.sqrt(0.682689 * 0.317311 / n)


def test_carrier_speed_given_directly_and_no_dispersion():
    sc = scenario("chaff.count=50", "carrier.mach=null", "carrier.speed_m_s=210.0",
                  "carrier.direction=[1.0, 1.0, 0.0]", "launcher.direction=[0.0, 0.0, -1.0]",
                  "launcher.speed_dispersion_m_s=0.0", "launcher.speed_m_s=20.0")
    vel = initial_cloud(sc).vel
    want = 210.0 * np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0) + [0.0, 0.0, -20.0]
    np.testing.assert_allclose(vel, np.broadcast_to(want, vel.shape), rtol=1e-13)


def test_omega_statistics():
    n = 20000
    sc = scenario(f"chaff.count={n}", "launcher.omega_rad_s=[100.0, -50.0, 20.0]",
                  "launcher.omega_dispersion_rad_s=30.0")
    w = initial_cloud(sc).omega
    assert np.all(np.abs(w.mean(0) - [100.0, -50.0, 20.0]) < 4 * 30.0 / math.sqrt(n))
    assert np.all(np.abs(w.std(0, ddof=1) - 30.0) < 4 * 30.0 / math.sqrt(2 * n))
    # Components independent: sample correlations within 4 standard errors of 0.
    c = np.corrcoef(w.T)
    assert np.max(np.abs(c[np.triu_indices(3, 1)])) < 4 / math.sqrt(n)


def test_chaff_mass():
    from taichi_chaff.scenario.schema import Chaff

    assert Chaff().mass_kg == pytest.approx(0.585e-3, rel=1e-12)  # 7800 * 0.1 mm * 25 * 30 mm^2
    c = scenario().chaff  # the shipped sled foil
    assert c.mass_kg == pytest.approx(c.density_kg_m3 * c.thickness_m * c.side_a_m * c.side_b_m,
                                      rel=1e-12)
    other = scenario("chaff.density_kg_m3=2700", "chaff.thickness_m=2e-5", "chaff.side_a_m=0.01",
                     "chaff.side_b_m=0.05")
    assert other.chaff.mass_kg == pytest.approx(2700 * 2e-5 * 0.01 * 0.05, rel=1e-12)


@pytest.mark.parametrize("a,b", [(0.025, 0.030), (0.01, 0.05), (0.04, 0.04)])
def test_plate_inertia_against_integration(a, b):
    """Thin uniform plate, a along x_b, b along z_b, normal y_b: the moments
    I_xx = int z^2 dm, I_yy = int (x^2 + z^2) dm, I_zz = int x^2 dm by a midpoint
    rule on a 2000 x 2000 grid (relative error ~1/(2 n^2) = 1.3e-7)."""
    m, n = 5.85e-4, 2000
    x = (np.arange(n) + 0.5) / n * a - 0.5 * a
    z = (np.arange(n) + 0.5) / n * b - 0.5 * b
    dm = m / n**2
    sx2, sz2 = n * np.sum(x**2) * dm, n * np.sum(z**2) * dm  # sums over the n x n grid
    want = np.array([sz2, sx2 + sz2, sx2])
    np.testing.assert_allclose(plate_inertia(m, a, b), want, rtol=1e-6)
