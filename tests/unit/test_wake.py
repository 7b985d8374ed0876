"""Host-side tests of the subject of tests/integration/test_wake.py."""

import numpy as np
import pytest
from scipy import integrate, optimize
from wake_common import DRAG_AREA, WAKE

from taichi_chaff.errors import ConfigError
from taichi_chaff.physics.launcher import carrier_speed
from taichi_chaff.physics.wake import WakeModel

from helpers import isolated, scenario


def model(*extra, ground=False):
    sc = isolated(*WAKE, f"ground.enabled={str(ground).lower()}", *extra)
    return WakeModel.of(sc, carrier_speed(sc)), sc


def half_width(w: WakeModel, s: float) -> float:
    u0 = w.deficit(s, 0.0)
    return optimize.brentq(lambda r: w.deficit(s, r * r) - 0.5 * u0, 1e-6, 1e3)


@pytest.mark.parametrize("s", [2.0, 20.0, 200.0])
def test_momentum_deficit_is_the_drag(s):
    """rho U int u_d 2 pi r dr = 1/2 rho U^2 C_D A at every distance behind the carrier."""
    w, _ = model()
    flux, _ = integrate.quad(lambda r: w.deficit(s, r * r) * 2 * np.pi * r, 0, np.inf)
    assert flux * w.speed == pytest.approx(0.5 * w.speed**2 * DRAG_AREA, rel=1e-6)


def test_far_wake_power_laws_and_spreading_rate():
    w, sc = model()
    s1, s2 = 200.0 * w.s0, 1600.0 * w.s0
    ratio = s2 / s1
    assert w.deficit(s2, 0.0) / w.deficit(s1, 0.0) == pytest.approx(ratio ** (-2 / 3), rel=0.01)
    assert half_width(w, s2) / half_width(w, s1) == pytest.approx(ratio ** (1 / 3), rel=0.01)
    for s in (1.0, 30.0):
        ds = 1e-4 * s
        slope = (half_width(w, s + ds) - half_width(w, s - ds)) / (2 * ds)
        assert w.speed / w.deficit(s, 0.0) * slope == pytest.approx(
            sc.carrier.wake.spreading_rate, rel=1e-6)


def test_base_ahead_and_drag_given_in_newtons():
    w, sc = model()
    assert w.deficit(0.0 + 1e-12, 0.0) == pytest.approx(w.speed, rel=1e-6)  # u_s = U at the base
    assert w.deficit(-0.5, 0.0) == 0.0  # nothing ahead of the carrier
    # the same wake from the drag in newtons at the carrier's speed (rho = 1.225 at sea level)
    drag = 0.5 * 1.225 * w.speed**2 * DRAG_AREA
    w2, _ = model("carrier.wake.drag_area_m2=null", f"carrier.wake.drag_n={drag}")
    assert w2.k == pytest.approx(w.k, rel=1e-3) and w2.s0 == pytest.approx(w.s0, rel=1e-3)


def test_ground_image_keeps_the_air_parallel_to_the_ground():
    w, _ = model("carrier.wake.axis_height_m=0.8", ground=True)
    t = 0.05  # the base is 11.9 m down the track
    x = np.array([[0.0, 0.0, z] for z in np.linspace(-2, 2, 9)])
    up, down = x + [0.0, 0.3, 0.0], x - [0.0, 0.3, 0.0]
    assert np.all(w.velocity(x, t)[:, 0] > 0.0)  # the air moves with the carrier
    np.testing.assert_allclose(w.velocity(up, t), w.velocity(down, t), rtol=1e-12)
    # near the ground the image adds to the wake: more than the wake alone
    alone, _ = model("carrier.wake.axis_height_m=0.8")
    assert np.all(w.velocity(x, t)[:, 0] > alone.velocity(x, t)[:, 0])


def test_wake_needs_a_drag():
    with pytest.raises(ConfigError, match="drag"):
        scenario("carrier.wake.enabled=true")
    with pytest.raises(ConfigError, match="one of"):  # both in one layer
        scenario("carrier.wake={enabled: true, drag_area_m2: 1, drag_n: 100}")
    # a later layer's drag replaces the other
    wake = scenario("carrier.wake.drag_area_m2=1", "carrier.wake.drag_n=100").carrier.wake
    assert wake.drag_area_m2 is None and wake.drag_n == 100
