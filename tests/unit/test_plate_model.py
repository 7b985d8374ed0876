"""Host-side tests of the subject of tests/integration/test_plate_model.py."""

import numpy as np
import pytest
from plate_model_common import PLATE, A, B, disk_radius

from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.physics.reference import ReferenceStep
from taichi_chaff.physics.solver import plate_inertia

from helpers import isolated


def test_rotational_lift_is_kutta_joukowski_of_thin_airfoil_circulation():
    """Edge-on plate in a flow along x_b, pitching about z_b at w: the rotational lift is
    kappa (C_R / 4) rho S c |w| V perpendicular to the flow, C_R = pi, c = a (the chord
    across the axis), kappa = AR / (2 + sqrt(AR^2 + 4)) with AR = b / a (Helmbold), in
    the direction w x v_r (Magnus). Isolated as the difference of the oracle's force
    with and without C_R."""
    speed, w = 100.0, 300.0
    vel = np.array([[speed, 0.0, 0.0]])
    q = np.array([[0.0, 0.0, 0.0, 1.0]])
    omega = np.array([[0.0, 0.0, w]])
    ones = np.ones(1)
    forces = []
    for cr in (np.pi, 0.0):
        sc = isolated(*PLATE, "chaff.count=1", f"aero.rotational_lift_cr={cr}",
                      "aero.added_mass=false")
        forces.append(ReferenceStep(sc).load(vel, q, omega, ones, ones)[0][0])
    lift = forces[0] - forces[1]
    rho = isa(0.0).density_kg_m3
    ar = B / A
    kappa = ar / (2.0 + np.sqrt(ar * ar + 4.0))
    want = kappa * np.pi / 4.0 * rho * A * B * A * w * speed
    assert np.linalg.norm(lift) == pytest.approx(want, rel=1e-12)
    direction = np.cross(omega[0], vel[0])
    np.testing.assert_allclose(lift / np.linalg.norm(lift), direction / np.linalg.norm(direction),
                               atol=1e-12)


def test_damping_in_the_free_stream_is_linear_in_w_at_large_normal_speed():
    """Broadside plate in a flow along its normal at V, pitching slowly about x_b (|w| L
    < V): the strip integral gives exactly M_x = -c rho V (a b^3 / 12) w_x, the free
    stream's damping; the still-air form of eq. (19) is quadratic in w and far smaller."""
    speed, w = 50.0, 20.0
    sc = isolated(*PLATE, "chaff.count=1", "aero.stream_damping=true")
    ref = ReferenceStep(sc)
    vel = np.array([[0.0, -speed, 0.0]])
    q = np.array([[0.0, 0.0, 0.0, 1.0]])
    omega = np.array([[w, 0.0, 0.0]])
    ones = np.ones(1)
    _, m_b, cbd, flow = ref.load(vel, q, omega, ones, ones)
    _, kd = ref.rates(omega, np.zeros((1, 3)), cbd, flow)
    rho = isa(0.0).density_kg_m3
    inertia = plate_inertia(sc.chaff.mass_kg, A, B)[0] + 16.0 / 45.0 * rho * disk_radius() ** 5
    want = cbd[0] * rho * speed * A * B**3 / 12.0 / inertia
    assert kd[0, 0] == pytest.approx(want, rel=1e-9)
