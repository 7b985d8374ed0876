"""Physics of the Taichi model against closed-form results and symmetries.

Free flight without aerodynamics is a parabola and a uniform rotation; a
broadside plate falls at the terminal speed of its drag coefficient; a plate
spinning in still air slows as w0 / (1 + k w0 t); the model is mirror-symmetric;
the triad stays orthonormal; fixed steps converge at second order, adaptive steps at
the rate of their tolerance, and the extents converge as dt halves."""

import numpy as np

from helpers import mirror_state, random_state


def test_mirror_map_properties():
    """The map used above: nd mirrored, nh -> -(mirrored nh), a proper rotation, and
    the body spin map w -> (-wx, -wy, wz) mirrors the ground-frame angular velocity
    as the pseudovector it is."""
    st = random_state(16, seed=9)
    m = mirror_state(st)
    R, Rm = st.triad(), m.triad()
    assert np.allclose(np.linalg.det(Rm), 1.0)
    assert np.allclose(Rm[:, :, 1], R[:, :, 1] * [1, 1, -1])  # nd mirrored
    assert np.allclose(Rm[:, :, 2], -(R[:, :, 2] * [1, 1, -1]))  # nh -> -(mirrored nh)
    # Pseudovector: w_g' = -P w_g.
    wg, wgm = np.einsum("nij,nj->ni", R, st.omega), np.einsum("nij,nj->ni", Rm, m.omega)
    assert np.allclose(wgm, -(wg * [1, 1, -1]))
