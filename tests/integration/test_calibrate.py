"""Calibration recovers a known parameter from synthetic extents."""

import numpy as np
import pytest

from taichi_chaff.driver.runner import run
from taichi_chaff.ensembles.calibrate import calibrate, write_outputs
from taichi_chaff.ensembles.sweep import member_seed
from taichi_chaff.scenario.load import load_scenario

# Over the sled scenario: a steel-like foil, damping scale 1 and no imagers.
BASE = {"chaff": {"count": 40, "density_kg_m3": 7800.0}, "launcher": {"stack_spacing_m": 1e-4},
        "interference": {"enabled": False}, "aero": {"cp_arm": "reversed", "damping_scale": 1.0},
        "ground": {"enabled": False}, "cameras": [],
        "time": {"duration_s": 0.06, "output_interval_s": 0.01}}


TRUE_DENSITY = 4000.0


def _synthetic(path):
    """Extents of the true density, averaged over the seeds the fit will use."""
    sc = load_scenario(BASE)
    rows = []
    for i in range(2):
        r = run(BASE, overrides=[f"chaff.density_kg_m3={TRUE_DENSITY}", f"seed={member_seed(sc.seed, i)}"])
        rows.append(np.stack([r.extents[c] for c in ("t", "x_len", "y_len", "z_len")], 1))
    ext = np.mean(rows, axis=0)[1:]
    np.savetxt(path, ext, delimiter=",", header="t,x_len,y_len,z_len", comments="")


def test_recovers_density_and_flags_unconstrained(tmp_path):
    meas = tmp_path / "measured.csv"
    _synthetic(meas)
    # ground.height_m far below the cloud cannot be constrained by these data.
    fit = calibrate(BASE, meas, ["chaff.density_kg_m3=2000:9000", "ground.height_m=-300:-100"],
                    seeds=2, starts=1, holdout_after=0.04)
    density, ground = fit.value
    assert abs(density - TRUE_DENSITY) / TRUE_DENSITY < 0.10
    rel_std = fit.std / np.array([7000.0, 200.0])  # relative to the bound ranges
    assert rel_std[1] > 10 * rel_std[0]
    assert fit.rms_holdout is not None and fit.rms_holdout < 0.10
    write_outputs(fit, BASE, meas, tmp_path / "out")
    for name in ("fitted_scenario.yaml", "fit.csv", "report.md", "fit.png"):
        assert (tmp_path / "out" / name).exists()
    fitted = load_scenario(str(tmp_path / "out" / "fitted_scenario.yaml"))
    assert fitted.chaff.density_kg_m3 == pytest.approx(density)
