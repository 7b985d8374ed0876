"""The single-plate suite (``taichi-chaff validate --plates``, docs/plates.md).

Each test holds one comparison to a stated tolerance, with its reason. Where a model
disagrees with the published experiment, the test asserts what the model does and why it
must (a stable trim, a moment that does no work over a turn); docs/plates.md shows the
published value beside it. The steady-flight values are checked against the force
balance worked here from the coefficient table, not against numbers of the suite's own."""

from __future__ import annotations

import math

import numpy as np
import pytest
from plates_common import MODELS, PRESETS, TUMBLING, _table_trim

from taichi_chaff.physics.aero import scenario_table
from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.validation.plates import free_fall, release, rig

G = 9.80665


def _rho(sc) -> float:
    return isa(sc.atmosphere.altitude_m, sc.atmosphere.temperature_offset_k).density_kg_m3


@pytest.mark.parametrize("name", TUMBLING)
def test_shipped_foil_tumbles_as_in_the_experiments(name):
    """Belmonte, Eisenberg & Moses (1998) saw strips tumble above Fr_c = 0.67; the
    schema's foil falls at Fr = U / sqrt(g l) of about 6 on its broadside terminal speed.
    The physical preset and the schema's default model (the paper's equations, the
    physical arm, the strip damping unscaled) tumble there: every foil turns the same
    way, more than a turn per window. Tolerance: the regime only (a qualitative
    observation in the experiments)."""
    p, _ = free_fall.free_fall_point(name, MODELS[name], free_fall.SHIPPED_DENSITY)
    fr = free_fall.froude(p.terminal_m_s, p.chord_m)
    assert fr > free_fall.BELMONTE_FR_C + free_fall.BELMONTE_FR_C_ERR
    assert p.regimes == ["tumbling"] * len(free_fall.FREE_FALL_PITCH_DEG)


@pytest.mark.skipif("paper" not in MODELS, reason="needs the paper preset")
def test_paper_preset_falls_broadside_at_the_terminal_speed():
    """The paper preset does not tumble where the experiments do (docs/plates.md): with
    the centre of pressure mirrored, broadside is a stable trim (above the angle where the
    table's centre of pressure crosses mid-chord the mirrored arm turns the plate to
    90 deg), and the foil released flat descends broadside. Then its descent speed is
    the terminal speed sqrt(2 m g / (rho S C_N)) within 1 %: the foil stays within 5 deg
    of broadside, where cx' = C_N sin(alpha) differs from C_N by under 0.4 %."""
    p, _ = free_fall.free_fall_point("paper", MODELS["paper"], free_fall.SHIPPED_DENSITY)
    assert p.regime == "steady" and "tumbling" not in p.regimes
    assert p.alpha_deg > 85.0
    assert p.descent_m_s == pytest.approx(p.terminal_m_s, rel=0.01)
    assert p.glide_deg > 85.0


@pytest.mark.skipif("physical_stream" not in MODELS, reason="needs aero.stream_damping")
def test_free_stream_damping_glides_at_the_trim_of_the_table():
    """The physical preset with the strip damping in the free stream does not tumble where
    the experiments do (docs/plates.md): that damping holds the foil at the static trim,
    where Table 1's centre of pressure reaches mid-chord, and it glides. Steady gliding
    flight then fixes, from the table alone, the path angle below the horizontal,
    tan(gamma) = cx'/cy', and the air speed, sqrt(2 m g / (rho S sqrt(cx'^2 + cy'^2))).
    Tolerances: 1 deg on the angles (the table is interpolated on a 2.5 deg grid), 2 % on
    the descent speed (the residual transient over the window)."""
    aero = MODELS["physical_stream"]
    p, _ = free_fall.free_fall_point("physical_stream", aero, free_fall.SHIPPED_DENSITY)
    sc = free_fall.free_fall_scenario(aero, free_fall.SHIPPED_DENSITY, 1, 1.0, 1e-3)
    trim = _table_trim(sc)
    cx, cy, _ = (float(c) for c in scenario_table(sc.aero).lookup(0.1, trim, 0.0))
    gamma = math.degrees(math.atan2(cx, cy))
    c = sc.chaff
    speed = math.sqrt(2 * c.mass_kg * G / (_rho(sc) * c.side_a_m * c.side_b_m * math.hypot(cx, cy)))
    assert p.regimes == ["steady"] * len(free_fall.FREE_FALL_PITCH_DEG)
    assert p.alpha_deg == pytest.approx(trim, abs=1.0)
    assert p.glide_deg == pytest.approx(gamma, abs=1.0)
    assert p.descent_m_s == pytest.approx(speed * math.sin(math.radians(gamma)), rel=0.02)


# --- Comparison 3: release at Mach 0.7 ---------------------------------------------------
@pytest.mark.parametrize("name", PRESETS)
def test_release_at_mach_07_lies_between_the_broadside_and_edge_on_flights(name):
    """A foil released at the sled's conditions loses 90 % of its airspeed within no less
    than the path of a broadside plate, L ln 10 with L = 2 m / (rho S C_N) (C_N is the
    largest cx' of the table): 2 % below it allowed for the gravity's work over a flight
    of tens of milliseconds. With the mirrored arm (paper) a foil released within 60 deg
    of edge-on is turned edge-on and flies edge-on until it has slowed, and the one
    released at 90 deg stays broadside. No path is longer than L ln 10 on cx0, the
    smallest cx', and the foil released edge-on (pitch 0, alpha 6 deg) comes within 10 %
    of it: gravity's push over the 1-2 s flight allowed, and what the others lose while
    they turn. With the physical arm (physical) every foil pitches up to its trim within
    a few milliseconds."""
    pitches = (0.0, 30.0, 60.0, 75.0, 90.0)  # as many foils as the free fall: its kernels
    r, _ = release.release(name, MODELS[name], pitch_deg=pitches, duration=3.0)
    d = np.asarray(r.distance_m)
    assert np.all(np.isfinite(r.time_s))
    assert np.all(d >= 0.98 * r.bound_broadside_m), d
    sc = rig.base_scenario(MODELS[name])
    if sc.aero.cp_arm == "reversed":
        flight = np.asarray(r.time_s)
        assert np.all(np.asarray(r.edge_on_s)[:3] > 0.95 * flight[:3])
        assert d[0] == pytest.approx(r.bound_edge_on_m, rel=0.10)
        assert np.all(d <= 1.10 * r.bound_edge_on_m)
        assert r.edge_on_s[4] == 0.0 and d[4] < 1.5 * r.bound_broadside_m
    else:
        assert max(r.edge_on_spell_s) < 0.01
