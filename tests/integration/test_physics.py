"""Physics of the Taichi model against closed-form results and symmetries.

Free flight without aerodynamics is a parabola and a uniform rotation; a
broadside plate falls at the terminal speed of its drag coefficient; a plate
spinning in still air slows as w0 / (1 + k w0 t); the model is mirror-symmetric;
the triad stays orthonormal; fixed steps converge at second order, adaptive steps at
the rate of their tolerance, and the extents converge as dt halves."""

import math

import numpy as np
import pytest
from physics_common import FIXED, check_mirror, mirror_pair
from scipy.spatial.transform import Rotation

from taichi_chaff.driver.runner import run
from taichi_chaff.physics.aero import load_table
from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.physics.damping import rate_table
from taichi_chaff.physics.launcher import CloudState, initial_cloud
from taichi_chaff.physics.solver import Simulation, plate_inertia

from helpers import GRAVITY, ISOLATED, isolated, max_rel_err, random_state, scenario

STEPPING = pytest.mark.parametrize("stepping", [FIXED, "time.rtol=1e-3"], ids=["fixed", "adaptive"])


def plates(pos, vel, quat=(0.0, 0.0, 0.0, 1.0), omega=(0.0, 0.0, 0.0)) -> CloudState:
    """State of a few chaffs; each argument is one row or one row per chaff."""
    arr = [np.atleast_2d(np.asarray(x, float)) for x in (pos, vel, quat, omega)]
    n = max(len(a) for a in arr)
    arr = [np.broadcast_to(a, (n, a.shape[1])).copy() for a in arr]
    return CloudState(*arr, grounded=np.zeros(n, np.int32))


@STEPPING
def test_free_fall_parabola(stepping):
    """Aerodynamics and ground off: x = x0 + v0 t + g t^2 / 2, exactly for the
    trapezoidal update, so only rounding is allowed: 1e-9 of the displacement
    over 1000 steps (a step parameter rounded to f32 gives 5e-8)."""
    tol = 1e-9
    st = random_state(32, seed=2)
    sc = isolated("chaff.count=32", "aero.enabled=false", "ground.enabled=false", "time.dt_s=5e-4",
                  stepping)
    sim = Simulation(sc, state=st)
    sim.advance(1000)
    t = 1000 * 5e-4
    got = sim.state()
    want = st.pos + st.vel * t + 0.5 * GRAVITY * t * t
    assert max_rel_err(got.pos - st.pos, want - st.pos) < tol
    assert max_rel_err(got.vel - st.vel, np.broadcast_to(GRAVITY * t, st.vel.shape)) < tol


@STEPPING
def test_torque_free_uniform_rotation(stepping):
    """No aerodynamics, scalar-J model: omega is constant in the body frame, so the
    attitude after time t is R0 exp(t [w]x) exactly (angles up to 200 rad here);
    the error, relative to the rotation angle, is rounding: below 1e-10 (single-
    precision sub-step rotations give 2e-6)."""
    tol = 1e-10
    st = random_state(32, seed=3)
    sc = isolated("chaff.count=32", "aero.enabled=false", "ground.enabled=false", "time.dt_s=1e-4",
                  stepping)
    sim = Simulation(sc, state=st)
    sim.advance(1000)
    t = 1000 * 1e-4
    got = sim.state()
    want = Rotation.from_quat(st.quat) * Rotation.from_rotvec(st.omega * t)
    err = (Rotation.from_quat(got.quat) * want.inv()).magnitude()
    angle = np.linalg.norm(st.omega, axis=1) * t
    assert np.array_equal(got.omega, st.omega)
    assert np.max(err / np.maximum(angle, 1.0)) < tol


@pytest.mark.parametrize("height", [0.0, 0.3])  # 0.3 is not a binary32 number
def test_ground_stops_chaffs_exactly(height):
    """No aerodynamics: each chaff follows its parabola until the first step at or
    below the ground, then sits exactly at the ground height with zero velocity and
    spin; grounded_frac counts exactly the chaffs whose parabola is below it."""
    dt = 1e-3
    ov = [*ISOLATED, FIXED, "aero.enabled=false", "chaff.count=500", "launcher.speed_m_s=2.0",
          "launcher.speed_dispersion_m_s=1.0", "launcher.omega_dispersion_rad_s=50",
          f"launcher.position_m=[0.5, {1.5 + height}, -1.0]",
          f"ground.height_m={height}", f"time.dt_s={dt}", "time.duration_s=1.5"]
    res = run(None, overrides=ov, plots=False)
    c0 = initial_cloud(scenario(*ov))
    y0, vy = c0.pos[:, 1], c0.vel[:, 1]
    # Landing time: root of y0 + vy t - g t^2 / 2 = height; landed at the next step.
    t_hit = (vy + np.sqrt(vy**2 + 2 * 9.80665 * (y0 - height))) / 9.80665
    k_hit = np.ceil(t_hit / dt - 1e-9)
    assert 0.05 < np.mean(t_hit < 1.0) < 0.95  # grounding spread over the run
    for t, st in zip(res.times, res.snapshots):
        y_parab = y0 + vy * t - 0.5 * 9.80665 * t * t
        down = y_parab <= height
        assert np.array_equal(st.grounded == 1, down), t
        assert res.at(t)["grounded_frac"] == pytest.approx(np.mean(down), abs=1e-12)
        assert np.all(st.pos[down, 1] == height)
        assert np.all(st.vel[down] == 0.0) and np.all(st.omega[down] == 0.0)
        assert np.all(st.pos[~down, 1] > height)
        # Where it landed: x0 + v0 t at the landing step, to rounding.
        t_land = k_hit[down] * dt
        want = c0.pos[down][:, [0, 2]] + c0.vel[down][:, [0, 2]] * t_land[:, None]
        np.testing.assert_allclose(st.pos[down][:, [0, 2]], want, rtol=1e-11, atol=1e-12)
    assert res.extents["grounded_frac"][-1] == 1.0


@pytest.mark.parametrize("overrides", [
    (),
    # 1 cm thick, 25 t/m^3: falls at ~78 m/s, Mach 0.24, inside the Mach axis.
    ("chaff.thickness_m=0.01", "chaff.density_kg_m3=25000", "atmosphere.altitude_m=5000"),
], ids=["sea-level", "heavy-5-km-mach-0.24"])
def test_broadside_terminal_speed(overrides):
    """nd vertical, falling straight down, no spin: no lift and no moment, so the
    plate stays broadside and tends to v_t = sqrt(2 m g / (rho S cx(M, 90, 90)))."""
    dt = 1e-3
    sc = isolated("chaff.count=4", "ground.enabled=false", f"time.dt_s={dt}", *overrides)
    atm = isa(sc.atmosphere.altitude_m)
    m, S = sc.chaff.mass_kg, sc.chaff.side_a_m * sc.chaff.side_b_m
    table = load_table(None)
    v_t = 3.0
    for _ in range(60):  # fixed point of v = sqrt(2 m g / (rho S cx(v / a)))
        cx = float(table.lookup(v_t / atm.sound_speed_m_s, 90.0, 90.0)[0])
        v_t = math.sqrt(2 * m * 9.80665 / (atm.density_kg_m3 * S * cx))
    yaw = np.radians([0.0, 30.0, 75.0, 140.0])  # headings about the vertical: nd = +y
    quat = Rotation.from_rotvec(yaw[:, None] * [0.0, 1.0, 0.0]).as_quat()
    st = plates([0.0, 5000.0, 0.0], [0.0, -0.8 * v_t, 0.0], quat)
    sim = Simulation(sc, state=st)
    # The speed error decays as exp(-2 g t / v_t): 12 time constants.
    nsteps = int(max(3.0, 12 * v_t / (2 * 9.80665)) / dt)
    sim.advance(nsteps)
    got = sim.state()
    np.testing.assert_allclose(-got.vel[:, 1], v_t, rtol=5e-3)
    assert np.max(np.abs(got.vel[:, [0, 2]])) < 1e-9 * v_t
    assert np.all(got.triad()[:, 1, 1] > 1.0 - 1e-12)  # nd still vertical
    assert np.all(got.omega == 0.0)


@pytest.mark.parametrize("model,scale", [("scalar_j", 1.0), ("euler", 1.0), ("scalar_j", 3.0)])
def test_quadratic_spin_down(model, scale):
    """Spin about a principal in-plane axis with zero airspeed: the strip-model
    moment is -s c rho E w|w| with E = a b^4 / 64 (x_b) or b a^4 / 64 (z_b) and s
    = aero.damping_scale, so w(t) = w0 / (1 + k w0 t), k = s c rho E / I,
    c = cx(0.1, 90, 90) (Mach clamped at the table's minimum).  Chaff 0 spins about
    x_b, chaff 1 about z_b; 1000 steps (0.05 s), in which gravity adds 0.5 m/s of
    airspeed.  Measured deviation of w: 1.7e-4 at s = 1, growing with s as the spin
    falls while the airspeed grows."""
    wind = np.array([3.0, 0.0, 2.0])
    sc = isolated("chaff.count=2", "ground.enabled=false", f"rotation.model={model}",
                  f"atmosphere.wind_m_s=[{wind[0]}, {wind[1]}, {wind[2]}]",
                  f"aero.damping_scale={scale}")
    a, b = sc.chaff.side_a_m, sc.chaff.side_b_m
    E = np.array([a * b**4 / 64, b * a**4 / 64])
    # The damping model's rate table at theta = 0 (x_b) and 90 deg (z_b) is this E.
    rates = rate_table(a, b)
    np.testing.assert_allclose([rates[0, 0], rates[-1, 1]], E, rtol=1e-9)
    inertia = plate_inertia(sc.chaff.mass_kg, a, b)[[0, 2]]
    c = float(load_table(None).lookup(0.1, 90.0, 90.0)[0])
    k = scale * c * isa(0.0).density_kg_m3 * E / inertia
    w0 = 500.0
    omega = np.array([[w0, 0.0, 0.0], [0.0, 0.0, w0]])
    sim = Simulation(sc, state=plates([[0.0, 100.0, 0.0], [5.0, 100.0, 0.0]], wind, omega=omega))
    for _ in range(10):
        sim.advance(100)
        t, w = sim.time, sim.state().omega
        spin = np.array([w[0, 0], w[1, 2]])
        np.testing.assert_allclose(spin, w0 / (1 + k * w0 * t), rtol=1e-2, err_msg=str(t))
        k_fit = (1 / spin - 1 / w0) / t
        np.testing.assert_allclose(k_fit, k, rtol=1e-2, err_msg=str(t))
        assert np.all(w[0, 1:] == 0.0) and np.all(w[1, :2] == 0.0)
    assert np.all(spin < 0.85 * w0)  # a real slow-down, not a frozen spin


@pytest.mark.parametrize("model", ["scalar_j", "euler"])
def test_triad_orthonormal_after_fast_tumbling(model):
    """10^4 steps at up to 2000 rad/s: the stored quaternion keeps unit norm and the
    triad built from it, without renormalising, stays orthonormal to 1e-10."""
    st = random_state(32, seed=4)
    st.vel *= 0.1  # 0.5-30 m/s: long tumbling flights
    sc = isolated("chaff.count=32", "ground.enabled=false", f"rotation.model={model}")
    sim = Simulation(sc, state=st)
    sim.advance(10_000)
    got = sim.state()
    q = got.quat
    x, y, z, w = q.T
    R = np.stack([  # rotation matrix of (x, y, z, w) with no normalisation
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], 1)
    assert np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0)) < 1e-10
    assert np.max(np.abs(np.einsum("nki,nkj->nij", R, R) - np.eye(3))) < 1e-10
    assert np.max(np.abs(np.linalg.det(R) - 1.0)) < 1e-10
    assert np.all(np.isfinite(got.omega)) and np.max(np.abs(got.omega)) > 100.0  # still tumbling


def test_mirror_symmetry_isolated():
    """Mirror the aircraft cloud (launch along +z, spinning chaffs) in z = 0 and fly
    both 0.1 s with aerodynamics: the image of one is the other to 1e-8 relative
    (measured: 1.5e-15 for positions, 1.2e-13 for the triad)."""
    check_mirror(*mirror_pair(*ISOLATED), tol=1e-8)


def launch(t: float, *overrides: str, n: int = 100):
    """The sled's launch, n isolated chaffs and no ground, flown t seconds: the state and
    the steps taken per chaff (accepted, rejected; zero with fixed steps)."""
    sc = isolated(f"chaff.count={n}", "ground.enabled=false", *overrides)
    with Simulation(sc) as sim:
        sim.advance(int(round(t / sc.time.dt_s)))
        return sim.state(), np.array(sim.step_counts()) / n


def median_differences(a: CloudState, b: CloudState) -> np.ndarray:
    """Median over chaffs of |x_a - x_b|, |v_a - v_b| and the angle between the attitudes."""
    turn = (Rotation.from_quat(a.quat) * Rotation.from_quat(b.quat).inv()).magnitude()
    return np.median([np.linalg.norm(a.pos - b.pos, axis=1), np.linalg.norm(a.vel - b.vel, axis=1),
                      turn], axis=1)


def test_fixed_steps_converge_at_second_order():
    """The launch transient (10 ms: foils tumbling into trim at 240 m/s, the stiffest
    phase): halving dt from 5e-5 s shrinks the median change of position, velocity and
    attitude by 4 (second order) where first order would give 2. Measured: 4.3, 4.3 and
    4.2 (the first-order translation of earlier versions, with the semi-implicit
    damping, gave 1.7-2.0)."""
    runs = [launch(0.01, FIXED, f"time.dt_s={dt}")[0] for dt in (5e-5, 2.5e-5, 1.25e-5)]
    first, second = median_differences(*runs[:2]), median_differences(*runs[1:])
    assert np.all(first / second > 3.5), first / second


def test_adaptive_error_follows_the_tolerance():
    """50 ms of the launch against fixed steps of 3.125e-6 s: the adaptive error falls
    with time.rtol (global error proportional to the tolerance, docs/model.md, "Time
    stepping"), and at rtol = 1e-4 it is below that of fixed 5e-5 s steps, with fewer
    steps. Measured (median position, velocity, attitude error): 6.3 mm, 0.18 m/s,
    7.1 mrad at 1e-3; 0.48 mm, 0.015 m/s, 0.14 mrad at 1e-4 in 316 steps per chaff (and
    49 rejected); fixed steps 21 mm, 0.38 m/s, 2.1 mrad in 1000."""
    ref, _ = launch(0.05, FIXED, "time.dt_s=3.125e-6")
    fixed, _ = launch(0.05, FIXED)
    loose, _ = launch(0.05, "time.rtol=1e-3")
    tight, steps = launch(0.05, "time.rtol=1e-4")
    e_fixed, e_loose, e_tight = (median_differences(st, ref) for st in (fixed, loose, tight))
    assert np.all(e_loose / e_tight > 5.0), e_loose / e_tight
    assert np.all(e_tight < e_fixed) and steps.sum() < 0.5 * 0.05 / 5e-5, (e_tight, e_fixed, steps)


def test_adaptive_grounded_chaffs_take_no_steps():
    """Adaptive steps: a grounded chaff is skipped (no step is counted, its state is
    kept); the others fly, and those that reach the ground stop on it."""
    st = random_state(16, seed=6)
    st.pos[:4, 1] = 0.0
    st.grounded[:4] = 1
    st.pos[4:8, 1] = 0.01  # falling at 5-300 m/s: landed within the first steps
    st.vel[4:8, 1] = -np.abs(st.vel[4:8, 1])
    sc = isolated("chaff.count=16", "ground.height_m=0.0", "time.rtol=1e-3")
    with Simulation(sc, state=st) as sim:
        sim.advance(100)
        got, accepted = sim.state(), sim.read("accepted")
    assert np.all(accepted[:4] == 0) and np.all(accepted[4:] > 0)
    for name in ("pos", "vel", "quat", "omega"):
        assert np.array_equal(getattr(got, name)[:4], getattr(st, name)[:4]), name
    assert np.all(got.grounded[:8] == 1) and np.all(got.pos[4:8, 1] == 0.0)


@pytest.fixture(scope="module")
def sled_run():
    """sled_run(cp, dt, interference=False, every_steps=8): the sled case, 200 chaffs
    for 0.5 s, each run made once for the tests of this module."""
    runs = {}

    def get(cp, dt, interference=False, every_steps=8):
        key = (cp, dt, interference, every_steps)
        if key not in runs:
            ov = [f"interference.every_steps={every_steps}"] if interference else list(ISOLATED)
            runs[key] = run(None, overrides=[*ov, FIXED, "chaff.count=200", f"aero.cp_arm={cp}",
                                             f"time.dt_s={dt}", "time.duration_s=0.5",
                                             "time.output_interval_s=0.1"], plots=False)
        return runs[key]

    return get


DT_CASES = [(cp, t, col) for cp in ("physical", "reversed") for t in (0.2, 0.5)
            for col in ("x_len", "y_len", "z_len")]


@pytest.mark.parametrize("cp,t,col", DT_CASES)
def test_extents_converge_in_dt(sled_run, cp, t, col):
    """Sled case as shipped, 200 chaffs, fixed steps: the extents at 0.2 and 0.5 s
    converge as dt halves twice. The scheme is second order (docs/model.md, "Time
    stepping"), so each halving must shrink the change by nearly 4 (0.35x, plus 0.05 %
    for changes at round-off level), and the second change stay under 0.5 %. Measured:
    at most 0.20 % then 0.05 % with cp_arm=physical (Y max-min at 0.2 s), 0.10 % then
    0.025 % reversed (the first-order scheme before: 4.5 % then 2.1 %)."""
    a, b, c = (sled_run(cp, dt).at(t)[col] for dt in (5e-5, 2.5e-5, 1.25e-5))
    assert a > 0.5
    first, second = abs(b / a - 1.0), abs(c / b - 1.0)
    assert second < 0.005 and second < 0.35 * first + 0.0005, (first, second)


def check_finite(res):
    assert len(res.snapshots) == len(res.times) == 5
    for st in res.snapshots:
        for name in ("pos", "vel", "quat", "omega"):
            assert np.all(np.isfinite(getattr(st, name))), name
    for col, values in res.extents.items():
        assert np.all(np.isfinite(values)), col
    assert res.at(0.2)["y_len"] > 1.0  # it flew


def test_default_scenario_no_nan():
    """The embedded sled scenario as shipped (1000 chaffs, interference on), 0.2 s."""
    check_finite(run(None, overrides=["time.duration_s=0.2"], plots=False))
