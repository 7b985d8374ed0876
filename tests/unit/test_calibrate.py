"""Host-side tests of the subject of tests/integration/test_calibrate.py."""

import numpy as np
import pytest

from taichi_chaff.ensembles.calibrate import parameter_std, read_measured
from taichi_chaff.errors import ConfigError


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
