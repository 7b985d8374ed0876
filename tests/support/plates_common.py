"""What the plates tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

from __future__ import annotations

from scipy.optimize import brentq

from taichi_chaff.physics.aero import scenario_table
from taichi_chaff.validation.plates import rig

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
