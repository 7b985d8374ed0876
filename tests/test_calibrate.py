"""Calibration recovers a known parameter from synthetic extents."""

import numpy as np
import pytest

from taichi_chaff.driver.runner import run
from taichi_chaff.ensembles.calibrate import calibrate, parameter_std, read_measured, write_outputs
from taichi_chaff.ensembles.sweep import member_seed
from taichi_chaff.errors import ConfigError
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


@pytest.mark.parametrize("text,msg", [
    ("t,x_len\n0.1,1\n0.2,2\n", "y_len"),
    ("t,x_len,y_len\n0.2,1,1\n0.1,2,2\n", "increasing"),
    ("t,x_len,y_len\n0.1,nan,1\n0.2,2,2\n", "finite"),
])
def test_bad_measured_files(tmp_path, text, msg):
    p = tmp_path / "m.csv"
    p.write_text(text)
    with pytest.raises(ConfigError, match=msg):
        read_measured(p)
    with pytest.raises(ConfigError, match="cannot read"):
        read_measured(tmp_path / "missing.csv")


def _linear_trials(n_trials=2000, n=12, seeds=8, seed=0):
    """Monte Carlo of a linear two-parameter fit whose residual noise is correlated in
    time, like a cloud's extents: coverage of the stated 1-sigma, and of the white-noise
    estimate s^2 (J^T J)^-1 (what a single seed gives)."""
    rng = np.random.default_rng(seed)
    t = np.arange(1, n + 1) / n
    jac = np.stack([t, 0.3 + t**2], 1)
    chol = np.linalg.cholesky(0.05**2 * np.exp(-np.abs(t[:, None] - t[None]) / 0.5) + 1e-12 * np.eye(n))
    truth = np.array([2.0, 1.0])
    hit, hit_white = np.zeros(2), np.zeros(2)
    for _ in range(n_trials):
        measured = jac @ truth + chol @ rng.standard_normal(n)
        noise = (chol @ rng.standard_normal((n, seeds))).T  # one row per model seed
        fitted = np.linalg.lstsq(jac, measured - noise.mean(0), rcond=None)[0]
        seed_fun = jac @ fitted + noise - measured
        fun = seed_fun.mean(0)
        hit += np.abs(fitted - truth) < parameter_std(jac, fun, seed_fun, seeds)
        hit_white += np.abs(fitted - truth) < parameter_std(jac, fun, seed_fun[:1], seeds)
    return hit / n_trials, hit_white / n_trials


def test_stated_sigma_covers_the_truth_with_correlated_noise():
    """68 % expected; the tolerance (0.62-0.74) is 5 binomial sigma of 2000 trials plus
    the t-distribution's deficit for a covariance from 8 seeds (0.65)."""
    cover, cover_white = _linear_trials()
    assert np.all((0.62 < cover) & (cover < 0.74)), cover
    assert np.all(cover_white < 0.5), cover_white  # the old estimate: too small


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
