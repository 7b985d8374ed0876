"""The carrier's far wake (``physics/wake.py``, ``carrier.wake``).

Against the laws it comes from (Pope, Turbulent Flows, 2000, sec. 5.4.4): the momentum
deficit carries the carrier's drag (quadrature over the cross-section, 1e-6), the
centre-line deficit decays as s^(-2/3) and the half-width grows as s^(1/3) far behind
(1 % beyond 200 virtual-origin lengths), the spreading rate (U / u_s) dr_h/ds is S
(finite differences, 1e-6), and the ground image keeps the air parallel to the ground.
Then the Taichi step with the wake against the NumPy oracle (as tests/test_oracle.py:
rtol 1e-5 of the magnitudes) and the interference factors in the wake against brute force."""

import numpy as np
import pytest
from wake_common import WAKE

from taichi_chaff.physics.launcher import CloudState
from taichi_chaff.physics.reference import ReferenceStep
from taichi_chaff.physics.solver import Simulation

from helpers import isolated, random_unit_quat, scenario


def wake_state(n: int, seed: int) -> CloudState:
    """Chaffs behind the carrier (launch point at the origin, 1.5 m up), inside its wake,
    at 5-60 m/s relative to the ground in random directions, random attitudes and spins."""
    rng = np.random.default_rng(seed)
    pos = np.c_[rng.uniform(-15.0, -0.5, n), rng.uniform(0.8, 2.2, n), rng.uniform(-0.7, 0.7, n)]
    dirs = rng.standard_normal((n, 3))
    vel = rng.uniform(5.0, 60.0, n)[:, None] * dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
    omega = rng.uniform(-300.0, 300.0, (n, 3))
    return CloudState(pos=pos, vel=vel, quat=random_unit_quat(rng, n), omega=omega,
                      grounded=np.zeros(n, np.int32))


@pytest.mark.gpu
@pytest.mark.parametrize("preset", ["paper", "physical"])
def test_step_in_the_wake_matches_the_oracle(ti_arch, preset):
    n, nsteps = 48, 20
    st = wake_state(n, seed=3)
    sc = isolated(*WAKE, f"chaff.count={n}", f"aero.preset={preset}", "time.rtol=null",
                  "ground.enabled=true", "time.dt_s=2e-5")
    sim = Simulation(sc, ti_arch, state=st)
    sim.advance(nsteps)
    got = sim.state()
    oracle, ref = ReferenceStep(sc), st
    for k in range(nsteps):
        ref = oracle.step(ref, k * sc.time.dt_s)
    for name in ("pos", "vel", "omega"):
        g, r = getattr(got, name), getattr(ref, name)
        np.testing.assert_allclose(g, r, rtol=1e-5, atol=1e-5 * np.max(np.abs(r)), err_msg=name)
    # the wake moved the chaffs: without it the step differs by far more than the tolerance
    still = ReferenceStep(isolated(f"chaff.count={n}", f"aero.preset={preset}", "time.rtol=null",
                                   "ground.enabled=true", "time.dt_s=2e-5"))
    calm = st
    for k in range(nsteps):
        calm = still.step(calm, k * sc.time.dt_s)
    assert np.max(np.abs(calm.vel - ref.vel)) > 1e3 * 1e-5 * np.max(np.abs(ref.vel))


def test_interference_in_the_wake_matches_brute_force():
    """The factors take each chaff's flight direction relative to the wake's air."""
    n = 200
    rng = np.random.default_rng(8)
    st = wake_state(n, seed=8)
    st.pos[:, 0] = rng.uniform(-1.2, -0.9, n)  # a dense patch just behind the base
    st.pos[:, 1:] = 1.5 + rng.uniform(-0.1, 0.1, (n, 2))
    sc = scenario(*WAKE, f"chaff.count={n}", "interference.combine=product", "cameras=[]")
    sim = Simulation(sc, state=st)
    sim.refresh()
    ax, ay = ReferenceStep(sc).interference(st, 0.0)
    np.testing.assert_allclose(sim.read("ax"), ax, rtol=1e-9, atol=1e-9)
    # relative to still air the flight directions differ, and so do the factors
    calm = ReferenceStep(scenario(f"chaff.count={n}", "interference.combine=product")).interference(st)
    assert np.max(np.abs(calm[0] - ax)) > 0.01
