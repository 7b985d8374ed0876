"""Launch packets (``packets``; docs/model.md, "Packets").

The shedding time against its derivation (a foil under the face's suction moves the
release distance: quadrature of the motion, 1e-9); the packet step against the NumPy
oracle (rtol 1e-5 of the magnitudes, as tests/test_oracle.py); a packet shedding in a
wind and falling in still air against the packet's ODE with a continuous foil count
(solve_ivp, rtol 1e-9: the count within 1 foil, the velocity within 0.2 %); the release
(a shed foil starts in its leader's state at the face it left); and the foil count kept."""

import numpy as np
import pytest

from taichi_chaff.physics.launcher import CloudState
from taichi_chaff.physics.packets import PacketLayout, layout
from taichi_chaff.physics.reference import ReferenceStep
from taichi_chaff.physics.solver import Simulation
from taichi_chaff.validation.parts import packet_ode

from helpers import isolated, random_unit_quat


def packets_of(sizes) -> PacketLayout:
    """Packets of the given sizes, one after the other."""
    parts, lo = [], 0
    for s in sizes:
        lay = layout(s, None)
        parts.append((lay.owner + lo, lay.rank, lay.size))
        lo += s
    return PacketLayout(*(np.concatenate([p[k] for p in parts]) for k in range(3)))


def packet_states(sizes, seed):
    rng = np.random.default_rng(seed)
    n = sum(sizes)
    lay = packets_of(sizes)
    o = lay.owner
    dirs = rng.standard_normal((n, 3))
    vel = (rng.uniform(30.0, 280.0, n)[:, None] * dirs / np.linalg.norm(dirs, axis=1, keepdims=True))[o]
    st = CloudState(pos=rng.uniform(-5.0, 5.0, (n, 3))[o] + [0.0, 50.0, 0.0], vel=vel,
                    quat=random_unit_quat(rng, n)[o], omega=rng.uniform(-200, 200, (n, 3))[o],
                    grounded=np.zeros(n, np.int32))
    return st, lay


@pytest.mark.gpu
def test_packet_step_matches_the_oracle(ti_arch):
    sizes = [150, 80, 40, 20, 8, 2]  # 300 foils, as the other tests: one compiled field set
    st, lay = packet_states(sizes, seed=4)
    sc = isolated(f"chaff.count={len(st.pos)}", "packets.enabled=true", "aero.preset=physical",
                  "time.rtol=null", "ground.enabled=false", "packets.face_cp=-1e-12",
                  "atmosphere.wind_m_s=[5.0, 0.0, -2.0]")
    sim = Simulation(sc, ti_arch, state=st, layout=lay)
    nsteps = 20
    sim.advance(nsteps)
    got = sim.state()
    lead = lay.leaders
    sub = CloudState(*(getattr(st, k)[lead] for k in ("pos", "vel", "quat", "omega", "grounded")))
    oracle = ReferenceStep(sc)
    for k in range(nsteps):
        sub = oracle.packet_step(sub, lay.size[lead].astype(float), k * sc.time.dt_s)
    for name, g, r in (("pos", got.pos[lead], sub.pos), ("vel", got.vel[lead], sub.vel),
                       ("triad", got.triad()[lead], sub.triad())):
        np.testing.assert_allclose(g, r, rtol=1e-5, atol=1e-5 * np.max(np.abs(r)), err_msg=name)
    assert np.max(np.abs(sub.vel - st.vel[lead])) > 1.0  # the drag moved them
    assert sim.packed() == len(st.pos)  # nothing shed
    assert np.all(got.pos == got.pos[lay.owner])  # the foils ride with their leaders


@pytest.mark.parametrize("wind,vel0", [((100.0, 0.0, 0.0), (0.0, 0.0, 0.0)),  # at rest in a wind
                                       ((0.0, 0.0, 0.0), (0.0, -30.0, 0.0))])  # falling, still air
def test_packet_sheds_as_its_ode(wind, vel0):
    n0, t_end = 300, 0.06
    sc = isolated(f"chaff.count={n0}", "packets.enabled=true", "aero.preset=physical",
                  "ground.enabled=false", f"atmosphere.wind_m_s=[{wind[0]}, {wind[1]}, {wind[2]}]")
    lay = layout(n0, None)
    st = CloudState(pos=np.tile([0.0, 100.0, 0.0], (n0, 1)), vel=np.tile(vel0, (n0, 1)).astype(float),
                    quat=np.tile([0.0, 0.0, 0.0, 1.0], (n0, 1)), omega=np.zeros((n0, 3)),
                    grounded=np.zeros(n0, np.int32))
    sim = Simulation(sc, state=st, layout=lay)
    sim.advance(round(t_end / sc.time.dt_s))
    v_ode, n_ode = (a[-1] for a in packet_ode(sc, np.array(vel0, float), np.array([0.0, 1.0, 0.0]),
                                               n0, np.array(wind), np.array([t_end])))
    lead = lay.leaders[0]
    assert n0 - n_ode > 5  # it shed
    assert n_ode - 0.5 <= sim.packed() <= n_ode + 1.0  # the kernel releases whole foils
    v = sim.state().vel[lead]
    assert np.linalg.norm(v - v_ode) <= 2e-3 * np.linalg.norm(v_ode - wind)


def test_release_starts_a_foil_in_its_leaders_state_and_keeps_the_count():
    n0 = 300
    sc = isolated(f"chaff.count={n0}", "packets.enabled=true", "aero.preset=physical",
                  "ground.enabled=false", "time.rtol=null")
    lay = layout(n0, None)
    st = CloudState(pos=np.zeros((n0, 3)) + [0, 100, 0], vel=np.tile([240.0, 0.0, 0.0], (n0, 1)),
                    quat=np.tile([0.0, 0.0, 0.0, 1.0], (n0, 1)), omega=np.zeros((n0, 3)),
                    grounded=np.zeros(n0, np.int32))
    sim = Simulation(sc, state=st, layout=lay)
    lead = lay.leaders[0]
    pitch = sc.launcher.stack_spacing_m
    seen = 0
    for _ in range(200):
        before = sim.packed()
        sim.advance(1)
        assert sim.read("count").sum() == n0  # every foil in exactly one entity
        if sim.packed() < before:
            now = sim.state()
            free = np.flatnonzero((sim.read("grounded") == 0) & (np.arange(n0) != lead))
            new = free[np.abs(now.pos[free] - now.pos[lead]).max(axis=1) < 2 * n0 * pitch]
            new = new[np.all(now.vel[new] == now.vel[lead], axis=1)]  # not yet stepped
            assert len(new) == before - sim.packed()
            for k in new:
                assert np.array_equal(now.quat[k], now.quat[lead])
                off = (now.pos[k] - now.pos[lead]) @ [0.0, 1.0, 0.0]  # along the normal
                assert abs(off) >= (0.5 * sim.packed() + 0.5) * pitch * (1 - 1e-9)
            seen += len(new)
    assert seen >= 2
