"""What the predict tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

import json

import pytest

from taichi_chaff.ensembles.predict import predict

UNCERTAINTY = [{"key": "chaff.density_kg_m3", "dist": "uniform", "low": 2500.0, "high": 3000.0},
               {"key": "launcher.speed_m_s", "dist": "normal", "mean": 25.0, "sd": 2.0},
               {"key": "launcher.stack_spacing_m", "dist": "lognormal", "median": 2e-4, "sigma": 0.5}]


# Over the sled scenario: 20 foils, no imagers, 0.02 s.
TINY = {"chaff": {"count": 20}, "cameras": [], "uncertainty": UNCERTAINTY,
        "time": {"duration_s": 0.02, "output_interval_s": 0.01}}


# Over the sled scenario with its two imagers: the reduced cloud of the compare round trip
# (tests/test_compare.py), 300 foils for 0.3 s.
IMAGED = {"chaff": {"count": 300}, "uncertainty": UNCERTAINTY, "interference": {"enabled": False},
          "time": {"duration_s": 0.3, "output_interval_s": 0.05, "dt_s": 2e-4}}


def _tiny_set() -> list[str]:
    """TINY as --set options, the uncertainty as one YAML flow list."""
    sets = ["chaff.count=20", "cameras=[]", "time.duration_s=0.02", "time.output_interval_s=0.01",
            f"uncertainty={json.dumps(UNCERTAINTY)}"]
    return [a for s in sets for a in ("--set", s)]


@pytest.fixture(scope="module")
def imaged(tmp_path_factory):
    out = tmp_path_factory.mktemp("pred") / "imaged"
    return predict(IMAGED, members=3, out=out, workers=0, progress=False, images=True)
