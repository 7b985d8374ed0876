"""The quasi-steady plate model's terms against their closed forms (docs/model.md, "The
quasi-steady plate model"): added mass from rest, von Karman's spin-down of a disk-like
plate, the rotational lift's size and direction, the damping's free-stream limit.

The kernel is checked against the NumPy oracle in test_oracle.py; here the Taichi runs
(or the oracle's load, where a single term is isolated) are held to formulas written
from the sources, not from the code."""

import numpy as np
import pytest
from plate_model_common import PLATE, A, B, disk_radius

from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.physics.launcher import CloudState
from taichi_chaff.physics.solver import Simulation, plate_inertia

from helpers import isolated


def one(vel=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0), quat=(0.0, 0.0, 0.0, 1.0)) -> CloudState:
    """One chaff at the origin; the identity attitude has the normal y_b vertical."""
    return CloudState(pos=np.zeros((1, 3)), vel=np.array([vel], float),
                      quat=np.array([quat], float), omega=np.array([omega], float),
                      grounded=np.zeros(1, np.int32))


@pytest.mark.parametrize("added", [True, False])
def test_plate_released_from_rest_accelerates_at_g_m_over_m_plus_added_mass(added):
    """Horizontal plate, at rest in still air: drag is zero at the start, so the first
    steps accelerate it at g m / (m + m_a) with Lamb's disk m_a = 8/3 rho R^3 (g without
    added mass). 1 ms of 20 us steps: drag (v ~ 1 cm/s) changes this below 1e-4."""
    sc = isolated(*PLATE, f"aero.added_mass={str(added).lower()}", "chaff.count=1",
                  "time.rtol=null", "time.dt_s=2e-5")
    m = sc.chaff.mass_kg
    rho = isa(sc.atmosphere.altitude_m).density_kg_m3
    m_a = 8.0 / 3.0 * rho * disk_radius() ** 3 if added else 0.0
    with Simulation(sc, state=one()) as sim:
        sim.advance(50)
        v = sim.state().vel[0]
    want = -9.80665 * m / (m + m_a) * 50 * 2e-5
    assert v[1] == pytest.approx(want, rel=1e-4)
    assert abs(v[0]) < 1e-12 and abs(v[2]) < 1e-12
    if added:  # the added mass is not negligible: 6 % for this foil
        assert m_a / m > 0.03


def test_spin_about_the_normal_decays_as_von_karmans_disk():
    """Broadside in still air, spinning about its normal at w0: no crossflow, so the
    only moment is the rotating disk's, M = 1/2 rho w^2 R^5 C_M, C_M = 3.87 / sqrt(w R^2
    / nu), i.e. dw/dt = -C w^1.5 and w(t) = w0 / (1 + C sqrt(w0) t / 2)^2. The plate
    falls (broadside: no tangential flow) while it spins down."""
    w0, t_end = 2000.0, 0.5
    sc = isolated(*PLATE, "chaff.count=1", "time.duration_s=0.5")
    atm = isa(sc.atmosphere.altitude_m)
    nu = atm.kinematic_viscosity_m2_s
    i_n = plate_inertia(sc.chaff.mass_kg, A, B)[1]
    r = disk_radius()
    c = 0.5 * atm.density_kg_m3 * r**5 * 3.87 / np.sqrt(r * r / nu) / i_n
    with Simulation(sc, state=one(omega=(0.0, w0, 0.0))) as sim:
        sim.advance(int(round(t_end / sc.time.dt_s)))
        st = sim.state()
    want = w0 / (1.0 + 0.5 * c * np.sqrt(w0) * t_end) ** 2
    assert st.omega[0, 1] == pytest.approx(want, rel=1e-3)
    assert st.omega[0, 1] < 0.9 * w0  # it did spin down: the comparison is not trivial
    assert np.all(np.abs(st.omega[0, [0, 2]]) < 1e-9)
