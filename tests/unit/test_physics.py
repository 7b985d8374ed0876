"""Host-side tests of the subject of tests/integration/test_physics.py."""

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
