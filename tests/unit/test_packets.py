"""Host-side tests of the subject of tests/integration/test_packets.py."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from taichi_chaff.errors import ConfigError
from taichi_chaff.physics.packets import PacketModel, layout, packed_cloud

from helpers import scenario

RHO = 1.225  # sea level, ISA


def test_layout():
    lay = layout(10, 4)  # packets of 4, 4 and 2 foils
    assert list(lay.leaders) == [2, 6, 9] and list(lay.size[lay.leaders]) == [4, 4, 2]
    for lead in lay.leaders:
        ranks = sorted(lay.rank[lay.owner == lead])
        assert ranks == list(range(lay.size[lead]))  # each place in the order once
    assert lay.rank[0] == 1 or lay.rank[3] == 1  # an outer foil first
    assert list(layout(9, 4).size[layout(9, 4).leaders]) == [4, 5]  # no packet of one foil


def test_packed_launch_state():
    sc = scenario("chaff.count=50", "packets.enabled=true", "packets.foils_per_packet=25", "cameras=[]")
    st, lay = packed_cloud(sc)
    for lead in lay.leaders:
        members = lay.owner == lead
        for name in ("pos", "vel", "quat", "omega"):
            assert np.all(getattr(st, name)[members] == getattr(st, name)[lead]), name
        nd = st.triad()[lead][:, 1]
        np.testing.assert_allclose(nd, sc.launcher.direction, atol=1e-12)  # flat in the stack
    with pytest.raises(ConfigError, match="foils_per_packet"):
        scenario("packets.foils_per_packet=1")


@pytest.mark.parametrize("q", [1e3, 3.5e4])
def test_shed_time_is_the_time_to_move_the_release_distance(q):
    """A foil of mass m and area A under the suction |C_p| q moves d = chords sqrt(A)
    in 1 / (rate per face)."""
    sc = scenario("packets.face_cp=-0.7", "packets.release_chords=1.5")
    pk, c = PacketModel.of(sc), sc.chaff
    area = c.side_a_m * c.side_b_m
    accel = area * 0.7 * q / c.mass_kg
    d = 1.5 * np.sqrt(area)
    reach = solve_ivp(lambda t, y: [y[1], accel], (0, 1.0), [0.0, 0.0], rtol=1e-12, atol=1e-15,
                      events=lambda t, y: y[0] - d)
    speed = np.sqrt(2 * q / RHO)
    rate = pk.shed_rate(np.array([[speed, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]), RHO)[0]
    assert rate / 2 == pytest.approx(1.0 / reach.t_events[0][0], rel=1e-9)  # two faces side-on
