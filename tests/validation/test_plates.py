"""Long validation runs of the subject of tests/integration/test_plates.py."""

from __future__ import annotations

import pytest
from plates_common import MODELS, PRESETS, SETTLING, TUMBLING, _table_trim

from taichi_chaff.validation.plates import autorotation, free_fall, rig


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
