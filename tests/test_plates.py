"""The single-plate suite (``taichi-chaff validate --plates``, docs/plates.md).

Each test holds one comparison to a stated tolerance, with its reason. Where a model
disagrees with the published experiment, the test asserts what the model does and why it
must (a stable trim, a moment that does no work over a turn); docs/plates.md shows the
published value beside it. The steady-flight values are checked against the force
balance worked here from the coefficient table, not against numbers of the suite's own.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from taichi_chaff.cli import main
from taichi_chaff.physics.aero import scenario_table
from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.physics.reference import ReferenceStep
from taichi_chaff.validation.plates import autorotation, free_fall, release, rig, suite

G = 9.80665
MODELS = rig.models()
PRESETS = [m for m in ("paper", "physical") if m in MODELS]
# the variants whose strip damping settles a pinned or falling plate at a static trim
SETTLING = [m for m in ("paper", "physical_stream") if m in MODELS]
# the variants that tumble where Belmonte et al. saw strips tumble
TUMBLING = [m for m in ("default", "physical") if m in MODELS]


def _table_trim(sc) -> float:
    """The incidence (deg) at which the table's centre of pressure reaches mid-chord, for
    flow along the 25 mm side (sideslip 0, rotation about the span nh): the attitude at
    which the lift moment vanishes between edge-on and broadside."""
    tab = scenario_table(sc.aero)
    return brentq(lambda a: float(tab.lookup(0.1, a, 0.0)[2]) - 0.5, 45.0, 89.0)


def _rho(sc) -> float:
    return isa(sc.atmosphere.altitude_m, sc.atmosphere.temperature_offset_k).density_kg_m3


# --- Comparison 1: free fall --------------------------------------------------------------
def test_classifier_reads_the_four_regimes_from_synthetic_series():
    """The classifier against series whose regime is known by construction."""
    t = np.linspace(0.0, 2.0, 501)
    flat = np.radians(2.0 * np.sin(2 * np.pi * t))  # 4 deg peak to peak: steady
    flutter = np.radians(80.0 * np.sin(2 * np.pi * 1.5 * t))  # bounded, 6 reversals
    tumble = 12.0 * t + 0.3 * np.sin(12.0 * t)  # monotonic, 3.8 turns
    chaotic = np.where(t < 1.0, 12.0 * t, 12.0 - 12.0 * (t - 1.0))  # turns over, then back
    assert free_fall.classify(t, flat).regime == "steady"
    assert free_fall.classify(t, flutter).regime == "fluttering"
    assert free_fall.classify(t, tumble).regime == "tumbling"
    assert free_fall.classify(t, chaotic).regime == "chaotic"
    drift = np.radians(60.0 * t)  # one way, a third of a turn: not yet any regime
    assert free_fall.classify(t, drift).regime == "unsettled"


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


@pytest.mark.slow
def test_flutter_to_tumble_transition_against_belmonte():
    """The sweep of I* = rho_s h / (rho_f l) from 0.03 to 25 (docs/plates.md, "Free
    fall"). The models that tumble turn to tumbling at a Froude number within a factor 2
    of Belmonte's Fr_c = 0.67 +- 0.05: the factor covers our reading of their Fr (only the
    abstract's "ratio of characteristic times for downward motion and pendular
    oscillations" could be read: the length, half or whole chord, and the velocity, mean
    descent or terminal, are ours), and the plate (3-D, aspect ratio 1.2, in air) is not
    their strip. The variants whose damping settles the plate at a trim never tumble."""
    for name in MODELS:
        points, _ = free_fall.free_fall_sweep(name, MODELS[name])
        if name in TUMBLING:
            t = free_fall.transition(points)
            assert t.froude is not None, (name, t.note)
            assert free_fall.BELMONTE_FR_C / 2 < t.froude < 2 * free_fall.BELMONTE_FR_C, (name, t.note)
        else:
            assert all(p.regime != "tumbling" for p in points), name


# --- Comparison 2: a pinned plate in a wind ---------------------------------------------
@pytest.mark.parametrize("name", list(MODELS))
def test_the_models_moment_at_rest_does_no_work_over_a_turn(name):
    """Why no model here can autorotate on a pin: the moment of a plate at rest depends on
    its attitude alone, with the plate's symmetry M(theta + pi) = M(theta), so over a
    full turn it does no work (it is the gradient of a periodic potential). Tolerance:
    1e-9 q S c, rounding of a 1440-point mean of terms of order 1."""
    sc = rig.base_scenario(MODELS[name], chaff={"count": 1})
    ref = ReferenceStep(sc)
    assert abs(autorotation.lift_moment_work(ref, autorotation.smith_speed(sc))) < 1e-9


def test_load_without_added_mass_is_the_model_with_its_added_mass_off():
    """``ReferenceStep.load(added_mass=False)``, which the pinned plate takes its force
    from, is the force of the same model with ``aero.added_mass`` off, for a turning plate
    whose added mass changes the force; with ``added_mass=None`` it is the model's own.
    Tolerance: rounding (1e-12 relative)."""
    if "physical" not in MODELS:
        pytest.skip("no quasi-steady plate model")
    one = {"count": 1}
    with_ma = ReferenceStep(rig.base_scenario(MODELS["physical"], chaff=one))
    without = ReferenceStep(rig.base_scenario({**MODELS["physical"], "added_mass": False}, chaff=one))
    assert with_ma.added_mass > 0.0 and without.added_mass == 0.0
    v = np.array([[-30.0, -5.0, 2.0]] * 3)
    q = autorotation._plate_quat(np.radians([20.0, 50.0, 80.0]))
    w = np.array([[0.0, 0.0, 40.0]] * 3)
    ones = np.ones(3)
    f_off = with_ma.load(v, q, w, ones, ones, added_mass=False)[0]
    np.testing.assert_allclose(f_off, without.load(v, q, w, ones, ones)[0], rtol=1e-12)
    f_own = with_ma.load(v, q, w, ones, ones)[0]
    assert np.max(np.abs(f_own - f_off)) > 1e-6 * np.max(np.abs(f_off))


@pytest.mark.parametrize("name", PRESETS + SETTLING[1:])
def test_the_flow_retards_a_plate_turned_at_smiths_rate(name):
    """Smith (1970) measured free autorotation at omega c / (2 V) = 0.35 (Re 240 000):
    there the flow's mean torque on the turning plate is zero, and below it the flow
    drives the rotation. Here the mean torque over a revolution is a retarding one at
    every rate, 0.05 to 0.8: the damping is all the rate adds to the moment. Tolerance:
    the sign only; its size, q S c times 1e-3 to 1e2, is in docs/plates.md."""
    sc = rig.base_scenario(MODELS[name], chaff={"count": 1})
    ref = ReferenceStep(sc)
    speed = autorotation.smith_speed(sc)
    for rate in (0.05, 0.2, autorotation.SMITH_RATE, 0.8):
        cm, _, _ = autorotation.driven(ref, speed, rate)
        assert cm < 0.0, (rate, cm)


@pytest.mark.slow
@pytest.mark.parametrize("name", PRESETS + SETTLING[1:])
def test_a_pinned_plate_released_at_smiths_rate_spins_down(name):
    """So the plate released on its pin at omega c / (2 V) = 0.35 spins down and is
    trapped by the static moment: over the last tenth of 200 flow times c / V it turns
    less than half a turn, where Smith's rate would make 2.2. With the stronger damping
    (the paper preset, the free-stream damping) it has settled at a trim of the static
    moment by then: the table's mid-chord crossing with the physical arm, edge-on or
    broadside with the mirrored one, within 2 deg (the oscillation about it left)."""
    a = autorotation.autorotation(name, MODELS[name], flow_times=200.0, driven_rates=())
    assert abs(a.turns_last_tenth) < 0.5
    if name in SETTLING:
        sc = rig.base_scenario(MODELS[name], chaff={"count": 1})
        trims = [_table_trim(sc)] if sc.aero.cp_arm == "physical" else [0.0, 90.0]
        assert abs(a.rate_end) < 0.01
        assert min(abs(a.alpha_end_deg - t) for t in trims) < 2.0, (a.alpha_end_deg, trims)


@pytest.mark.parametrize("name", PRESETS + SETTLING[1:])
def test_mean_force_of_the_turning_plate(name):
    """A plate turned at a constant rate: the drag averaged over a revolution is the
    table's cx' averaged over the attitudes (no rate-dependent drag in either model), and
    a lift remains on average only where the model has a force that depends on the rate
    (the physical preset's rotational lift), in the Magnus sense Smith's lift has.
    Tolerances: 1e-3 on the drag (720 attitudes against 3600), 1e-9 on a mean lift that
    the plate's symmetry makes zero."""
    sc = rig.base_scenario(MODELS[name], chaff={"count": 1})
    ref = ReferenceStep(sc)
    speed = autorotation.smith_speed(sc)
    _, cl, cd = autorotation.driven(ref, speed, autorotation.SMITH_RATE)
    theta = np.linspace(0.0, 180.0, 3600, endpoint=False)
    alpha = np.degrees(np.arcsin(np.abs(np.sin(np.radians(theta)))))
    mach = speed / isa(0.0).sound_speed_m_s
    cx = scenario_table(sc.aero).lookup(np.full_like(alpha, mach), alpha, np.zeros_like(alpha))[0]
    assert cd == pytest.approx(float(np.mean(cx)), abs=1e-3)
    if sc.aero.model == "paper":
        assert abs(cl) < 1e-9
    else:
        assert cl > 0.0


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


# --- The command --------------------------------------------------------------------------
def test_plates_refuses_the_paper_options(capsys):
    assert main(["validate", "--plates", "--count", "10"]) == 2
    assert "--plates" in capsys.readouterr().err


def test_plates_checks_its_output_directory_first(tmp_path, monkeypatch, capsys):
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "f").write_text("x")

    def forbidden(*a, **k):
        raise AssertionError("computed before the output check")

    monkeypatch.setattr(suite, "free_fall_sweep", forbidden)
    assert main(["validate", "--plates", "-o", str(tmp_path / "taken")]) == 2
    assert "not empty" in capsys.readouterr().err
