"""The Taichi step against the NumPy oracle (``reference.ReferenceStep``).

Random states cover the whole (Mach, alpha, sideslip) table, fast spins and both
rotation models and centre-of-pressure arm signs.  Tolerances: f64, rtol 1e-5
with atol 1e-5 x the largest magnitude of the compared array, as asked of the
kernel (measured, as max |error| / max |value|: below 1e-15 after one step and
4e-15 after 20), and 1e-10 in test_f64_step_agrees_to_rounding; f32, 1e-4 of the
magnitude for velocity, spin and triad (measured up to 2.4e-6 after 20 steps)
and 1e-6 of the largest coordinate for positions (measured 3e-7)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from taichi_chaff.physics.launcher import CloudState
from taichi_chaff.physics.reference import ReferenceStep
from taichi_chaff.physics.solver import Simulation

from helpers import GRAVITY, isolated, max_rel_err, random_state

N = 64


N_SPECIAL = 5  # random_state's last chaffs: broadside, 2 x edge-on, 2 x zero airspeed


# The random chaffs and the edge-on ones; the exact broadside and zero-airspeed
# cases have tests of their own below.
COMPARABLE = np.r_[0:N - N_SPECIAL, N - 4, N - 3]


WIND = (4.0, 0.0, -3.0)


FIXED = "time.rtol=null"  # fixed steps of time.dt_s


MODELS = [("scalar_j", "physical"), ("scalar_j", "reversed"), ("euler", "physical"),
          ("euler", "reversed")]


def subset(st: CloudState, idx) -> CloudState:
    return CloudState(pos=st.pos[idx], vel=st.vel[idx], quat=st.quat[idx], omega=st.omega[idx],
                      grounded=st.grounded[idx])


def oracle_scenario(n, model, cp, *extra):
    """Fixed steps (the oracle's scheme), no ground, a wind."""
    return isolated(f"chaff.count={n}", f"rotation.model={model}", f"aero.cp_arm={cp}",
                    "ground.enabled=false", FIXED,
                    f"atmosphere.wind_m_s=[{WIND[0]}, {WIND[1]}, {WIND[2]}]",
                    *extra)


def run_both(sc, st, nsteps, arch="cpu"):
    sim = Simulation(sc, arch, state=st)
    sim.advance(nsteps)
    ref, oracle = st, ReferenceStep(sc)
    for _ in range(nsteps):
        ref = oracle.step(ref)
    return sim.state(), ref


def assert_close(got, ref, st, tol, pos_tol=None):
    """Each array to rtol=tol, atol=tol x its largest magnitude; the position also as a
    displacement from the start (a far stricter measure than the position itself)."""
    pairs = {"vel": (got.vel, ref.vel), "omega": (got.omega, ref.omega),
             "triad": (got.triad(), ref.triad()),
             "pos": (got.pos, ref.pos)}
    if pos_tol is None:
        pairs["displacement"] = (got.pos - st.pos, ref.pos - st.pos)
    for name, (g, r) in pairs.items():
        t = pos_tol if (name == "pos" and pos_tol is not None) else tol
        np.testing.assert_allclose(g, r, rtol=t, atol=t * np.max(np.abs(r)), err_msg=name)
    assert np.array_equal(got.grounded, ref.grounded)


@pytest.mark.gpu
@pytest.mark.parametrize("model,cp", MODELS)
def test_one_and_twenty_steps_f64(ti_arch, model, cp):
    st = subset(random_state(N, seed=11, wind=WIND), COMPARABLE)
    sc = oracle_scenario(len(COMPARABLE), model, cp)
    sim = Simulation(sc, ti_arch, state=st)
    oracle = ReferenceStep(sc)
    sim.advance(1)
    one = oracle.step(st)
    assert_close(sim.state(), one, st, 1e-5)
    # The step really moved the state: a nontrivial comparison.
    assert max_rel_err(one.omega, st.omega) > 1e-3 and max_rel_err(one.vel, st.vel) > 1e-3
    sim.set_state(st)
    sim.advance(20)
    ref = st
    for _ in range(20):
        ref = oracle.step(ref)
    assert_close(sim.state(), ref, st, 1e-5)


@pytest.mark.parametrize("nsteps", [1, 20])
def test_ground_and_grounded_chaffs_match_oracle(nsteps):
    """Chaffs just above the ground falling fast land in the first step; a chaff
    already grounded keeps its stored state exactly; the rest fly on."""
    st = subset(random_state(N, seed=5), COMPARABLE)
    n = len(st.pos)
    st.pos[:8, 1] = np.linspace(1e-4, 4e-3, 8)  # at least 100 m/s x 50 us = 5 mm per step
    st.vel[:8, 1] = -np.abs(st.vel[:8, 1]) - 100.0
    st.grounded[8] = 1
    st.pos[8, 1] = 0.0
    sc = isolated(f"chaff.count={n}", "ground.enabled=true", "ground.height_m=0.0", FIXED)
    got, ref = run_both(sc, st, nsteps)
    assert_close(got, ref, st, 1e-5)
    assert got.grounded[:8].all() and got.grounded.sum() < n
    assert np.all(got.pos[got.grounded == 1, 1] == 0.0)
    assert np.all(got.vel[:8] == 0.0) and np.all(got.omega[:8] == 0.0)
    for name in ("pos", "vel", "quat", "omega"):
        assert np.array_equal(getattr(got, name)[8], getattr(st, name)[8]), name


def test_f64_step_agrees_to_rounding():
    """Both sides in double precision: one step agrees to 1e-10 of the magnitudes
    (single-precision step parameters or locals would give ~1e-7)."""
    st = subset(random_state(N, seed=11, wind=WIND), COMPARABLE)
    got, ref = run_both(oracle_scenario(len(COMPARABLE), "euler", "physical"), st, 1)
    assert_close(got, ref, st, 1e-10)


@pytest.mark.parametrize("model,cp", [("scalar_j", "physical"), ("euler", "reversed")])
def test_one_and_twenty_steps_f32(model, cp):
    st = subset(random_state(N, seed=11, wind=WIND), COMPARABLE)
    sc32 = oracle_scenario(len(COMPARABLE), model, cp, "numerics.precision=f32")
    sc64 = oracle_scenario(len(COMPARABLE), model, cp)
    oracle = ReferenceStep(sc64)
    sim = Simulation(sc32, state=st)
    for nsteps in (1, 20):
        sim.set_state(st)
        sim.advance(nsteps)
        ref = st
        for _ in range(nsteps):
            ref = oracle.step(ref)
        got = sim.state()
        assert got.pos.dtype == np.float32
        assert_close(got, ref, st, 1e-4, pos_tol=1e-6)


def test_special_attitudes_in_kernel():
    """Exact special cases, checked on the physics rather than the oracle.

    Broadside (nd along the airspeed) and edge-on (nd normal to it) have no lift,
    so the force is a pure drag along -airspeed and (no spin at the start) no
    moment; with zero airspeed there is no aerodynamic force at all: dv = g dt. The
    edge-on chaffs are turned to fall along the airspeed, so that gravity, which tilts
    the velocity at the end of a step, leaves them edge-on.
    """
    st = random_state(N, seed=11, wind=WIND)
    for k, turn in ((N - 4, [0.0, 0.0, -np.pi / 2]), (N - 3, [np.pi / 2, 0.0, 0.0])):
        r = Rotation.from_rotvec(turn)  # the flow along nl (x), along nh (z), onto -y
        st.vel[k] = WIND + r.apply(st.vel[k] - WIND)
        st.quat[k] = (r * Rotation.from_quat(st.quat[k])).as_quat()
    sc = oracle_scenario(N, "scalar_j", "physical")
    sim = Simulation(sc, state=st)
    sim.advance(1)
    got = sim.state()
    dt = sc.time.dt_s
    air = st.vel - np.asarray(WIND)
    for k in (N - 5, N - 4, N - 3):  # broadside, edge-on (flow along nl, along nh)
        aero = (got.vel[k] - st.vel[k]) / dt - GRAVITY
        u = air[k] / np.linalg.norm(air[k])
        lateral = aero - (aero @ u) * u
        assert aero @ u < 0, k
        assert np.linalg.norm(lateral) < 1e-9 * (np.linalg.norm(aero) + 9.80665), k
        assert np.array_equal(got.omega[k], np.zeros(3)), k
        assert np.max(np.abs(got.triad()[k] - st.triad()[k])) < 1e-15, k
    # Broadside drag is the normal coefficient held from 80 deg, cn80 = cy80 cos 80 +
    # cx80 sin 80 = 1.340 (Table 1, Exp.; docs/aero_table.md); edge-on drag is cx0 ~ 0.01.
    # The step's drag is the mean of those at the start speed and at its Euler predictor.
    drag = [np.linalg.norm((got.vel[k] - st.vel[k]) / dt - GRAVITY) for k in (N - 5, N - 4)]
    k_q = [0.5 * 1.225 * 0.025 * 0.030 / sc.chaff.mass_kg * np.sum(air[k] ** 2) for k in (N - 5, N - 4)]
    cn80 = 0.222 * math.cos(math.radians(80.0)) + 1.322 * math.sin(math.radians(80.0))
    end = (1.0 - dt * (cn80 * k_q[0] - 9.80665) / np.linalg.norm(air[N - 5])) ** 2  # (V_end / V)^2
    assert drag[0] / k_q[0] == pytest.approx(cn80 * (1.0 + end) / 2, rel=1e-3)
    assert drag[1] / k_q[1] < 0.05
    for k in (N - 2, N - 1):  # zero airspeed
        np.testing.assert_allclose(got.vel[k], st.vel[k] + dt * GRAVITY, rtol=0,
                                   atol=1e-6 * dt * 9.80665)
        np.testing.assert_allclose(got.pos[k], st.pos[k] + dt * st.vel[k] + 0.5 * dt**2 * GRAVITY,
                                   rtol=0, atol=1e-12 * np.max(np.abs(st.pos[k])) + 1e-9)
    assert np.array_equal(got.omega[N - 1], np.zeros(3))
    # Spinning at zero airspeed: only the damping acts, which slows without reversing.
    w0, w1 = st.omega[N - 2], got.omega[N - 2]
    assert np.all(np.abs(w1[[0, 2]]) < np.abs(w0[[0, 2]])) and np.all(w1[[0, 2]] * w0[[0, 2]] > 0)


@pytest.mark.parametrize("nsteps", [1, 5])
def test_fully_shielded_chaffs_match_oracle(nsteps):
    """A twin 1 mm behind each chaff along its airspeed, with the same attitude, is in
    its wake at full overlap: c = a_l(0.065) = 1.08 >= 1, so a_x' = a_y' = 0 (eqs. 37-41,
    ``product``) and the kernel skips its aerodynamics (docs/performance.md, "Shielded
    chaffs"). Kernel and oracle agree; after one step the twins have fallen freely
    (dv = g dt, with the damping still turning them) and the chaffs in front have not."""
    front = subset(random_state(N, seed=11, wind=WIND), np.r_[0:N // 2])  # none edge-on
    n = len(front.pos)
    air = front.vel - np.asarray(WIND)
    twin = CloudState(pos=front.pos - 1e-3 * air / np.linalg.norm(air, axis=1, keepdims=True),
                      vel=front.vel, quat=front.quat, omega=front.omega, grounded=front.grounded)
    st = CloudState(*(np.concatenate([getattr(front, k), getattr(twin, k)])
                      for k in ("pos", "vel", "quat", "omega", "grounded")))
    sc = oracle_scenario(2 * n, "scalar_j", "physical", "interference.enabled=true")
    got, ref = run_both(sc, st, nsteps)
    ax, ay = ReferenceStep(sc).interference(st)
    assert np.all(ax[n:] == 0.0) and np.all(ay[n:] == 0.0) and np.all(ax[:n] == 1.0)
    assert_close(got, ref, st, 1e-5)
    if nsteps == 1:
        dt = sc.time.dt_s
        free = st.vel + dt * GRAVITY
        np.testing.assert_allclose(got.vel[n:], free[n:], rtol=1e-14, atol=1e-12)
        assert np.all(np.linalg.norm(got.vel[:n] - free[:n], axis=1) > 1e-3)
        assert max_rel_err(got.omega[n:], st.omega[n:]) > 1e-4


@pytest.mark.parametrize("nsteps", [1, 20])
def test_oracle_broadside_and_zero_airspeed(nsteps):
    """The exact special cases (broadside, edge-on, zero airspeed) through both."""
    st = random_state(N, seed=11, wind=WIND)
    got, ref = run_both(oracle_scenario(N, "scalar_j", "physical"), st, nsteps)
    assert np.all(np.isfinite(ref.omega)) and np.all(np.isfinite(ref.quat))
    assert_close(got, ref, st, 1e-5)


@pytest.mark.gpu
@pytest.mark.parametrize("interference", [False, True])
def test_lift_ratio_scales_the_interference_factor_only(ti_arch, interference):
    """k of eq. 41 (a_y' = k a_x', interference.lift_ratio = 0.8) relates the two
    interference factors: with interference off both are 1 whatever k (an isolated
    chaff has none), so k = 0.8 gives exactly the k = 1 step; on, in a cloud packed
    within the cutoff, it changes the step. Kernel and oracle agree in both cases."""
    st = subset(random_state(N, seed=11, wind=WIND), COMPARABLE)
    st.pos = 1e-3 * st.pos  # the 200 m box shrunk to 20 cm: neighbours within the 15 cm cutoff
    on = f"interference.enabled={str(interference).lower()}"
    one = {}  # k -> (kernel, oracle) after one step
    for k in (1.0, 0.8):
        sc = oracle_scenario(len(COMPARABLE), "euler", "physical", on, f"interference.lift_ratio={k}")
        for nsteps in (1, 20):
            got, ref = run_both(sc, st, nsteps, ti_arch)
            assert_close(got, ref, st, 1e-5)
            one.setdefault(k, (got, ref))
    for side in (0, 1):
        change = max_rel_err(one[0.8][side].vel - st.vel, one[1.0][side].vel - st.vel)
        assert change > 1e-3 if interference else change == 0.0


@pytest.mark.gpu
@pytest.mark.parametrize("model,interference", [("scalar_j", False), ("euler", True)])
def test_quasi_steady_plate_model_matches_oracle(ti_arch, model, interference):
    """aero.model quasi_steady (docs/model.md, "The quasi-steady plate model"): kernel and
    oracle agree after 1 and 20 steps, and each of its terms changes the step (the
    rotational lift, the added mass, the spin's skin friction, the damping in the free
    stream), so the comparison covers them all."""
    st = subset(random_state(N, seed=11, wind=WIND), COMPARABLE)
    if interference:
        st.pos = 1e-3 * st.pos  # neighbours within the cutoff
    on = f"interference.enabled={str(interference).lower()}"
    plate = ("aero.model=quasi_steady", on)
    variants = {"all": (), "no_lift": ("aero.rotational_lift_cr=0.0",),
                "no_added_mass": ("aero.added_mass=false",),
                "no_spin_friction": ("aero.spin_friction=false",),
                "no_stream_damping": ("aero.stream_damping=false",), "paper_model": None}
    steps = {}
    for name, extra in variants.items():
        if extra is None:  # the paper model: no plate terms, the damping in still air
            sc = oracle_scenario(len(COMPARABLE), model, "physical", on)
        else:
            sc = oracle_scenario(len(COMPARABLE), model, "physical", *plate, *extra)
        for nsteps in (1, 20):
            got, ref = run_both(sc, st, nsteps, ti_arch)
            assert_close(got, ref, st, 1e-5)
            steps.setdefault(name, got)
    full = steps.pop("all")
    for name, got in steps.items():
        change = max(max_rel_err(full.vel - st.vel, got.vel - st.vel),
                     max_rel_err(full.omega - st.omega, got.omega - st.omega))
        assert change > 1e-4, name


def test_one_compiled_step_follows_each_scenarios_terms():
    """The kernels read the terms at run time (physics/terms.py): one field set and its
    compiled step run the paper model, then the plate model with Euler's equations, a
    ground and no damping, then the paper model again, each as the oracle does, and the
    later scenarios compile no variant of the step."""
    st = subset(random_state(N, seed=7, wind=WIND), COMPARABLE)
    n = len(COMPARABLE)
    paper = oracle_scenario(n, "scalar_j", "physical")
    other = oracle_scenario(n, "euler", "reversed", "aero.model=quasi_steady", "ground.enabled=true",
                            "ground.height_m=-50.0", "aero.damping=none")
    variants, states = [], []
    fields = None
    for sc in (paper, other, paper):
        sim = Simulation(sc, state=st)
        assert fields is None or sim.fields is fields  # the pooled set, with its kernels
        fields = sim.fields
        sim.advance(20)
        ref = st
        oracle = ReferenceStep(sc)
        for _ in range(20):
            ref = oracle.step(ref)
        assert_close(sim.state(), ref, st, 1e-5)
        states.append(sim.state())
        variants.append(len(fields.step._primal.compiled_kernels))
        sim.close()
    assert variants[0] == variants[1] == variants[2]
    assert max_rel_err(states[1].omega - st.omega, states[0].omega - st.omega) > 1e-3
    assert np.array_equal(states[0].pos, states[2].pos)
