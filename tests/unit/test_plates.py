"""Host-side tests of the subject of tests/integration/test_plates.py."""

from __future__ import annotations

import numpy as np
import pytest
from plates_common import MODELS, PRESETS, SETTLING

from taichi_chaff.cli import main
from taichi_chaff.physics.aero import scenario_table
from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.physics.reference import ReferenceStep
from taichi_chaff.validation.plates import autorotation, free_fall, rig, suite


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
