"""Long validation runs of the subject of tests/integration/test_calibrate.py."""

import numpy as np
import pytest

from taichi_chaff.driver.runner import run
from taichi_chaff.ensembles.calibrate import calibrate


@pytest.mark.slow
def test_calibration_coverage_on_the_simulator(tmp_path):
    """20 synthetic problems with known truth (density of a 40-foil cloud, measured as one
    realisation with a seed of its own): the stated 1-sigma covers the truth in 9-19 of 20
    (68 % expected; 9-19 is the binomial 99 % range of 20 draws, widened by one)."""
    base = {"chaff": {"count": 40}, "interference": {"enabled": False}, "ground": {"enabled": False},
            "cameras": [], "time": {"duration_s": 0.1, "output_interval_s": 0.01, "dt_s": 1e-4}}
    rng = np.random.default_rng(7)
    hits = 0
    for k in range(20):
        truth = rng.uniform(3000, 6000)
        r = run(base, overrides=[f"chaff.density_kg_m3={truth}", f"seed={10_000 + k}"])
        ext = np.stack([r.extents[c] for c in ("t", "x_len", "y_len", "z_len")], 1)[1:]
        path = tmp_path / f"measured_{k}.csv"
        np.savetxt(path, ext, delimiter=",", header="t,x_len,y_len,z_len", comments="")
        fit = calibrate(base, path, ["chaff.density_kg_m3=1500:9000"], seeds=5, starts=1)
        hits += abs(fit.value[0] - truth) < fit.std[0]
    assert 9 <= hits <= 19, hits
