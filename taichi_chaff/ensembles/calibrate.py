"""Fit uncertain scenario parameters to measured cloud extents.

Bounded least squares (scipy.optimize.least_squares, trust-region reflective)
from a few quasi-random starts. The residuals are the relative mismatch between
the measured extents and the simulated ones averaged over several seeds; the
same seeds are used at every evaluation (common random numbers), so the
objective is a deterministic function of the parameters. Uncertainties come from
the Jacobian at the optimum and the residuals' covariance across seeds
(``parameter_std``; docs/calibration.md).
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import least_squares
from scipy.stats import qmc

from taichi_chaff.ensembles.sweep import member_seed
from taichi_chaff.errors import ConfigError, RunWarning, check_counts
from taichi_chaff.outdir import open_first
from taichi_chaff.plots.fit import plot_fit
from taichi_chaff.progress import Display
from taichi_chaff.scenario.load import check_input_size, load_scenario
from taichi_chaff.scenario.schema import Scenario

AXES = ("x_len", "y_len", "z_len")


@dataclass
class Measured:
    t: np.ndarray
    extents: dict[str, np.ndarray]  # axis column -> values (m)


def read_measured(path: str | Path) -> Measured:
    """CSV with columns t, x_len, y_len and optionally z_len (metres)."""
    check_input_size(path, f"--measured {path}")
    try:
        data = np.atleast_1d(np.genfromtxt(path, delimiter=",", names=True, comments="#"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"--measured {path}: cannot read ({str(exc).splitlines()[0]})") from None
    names = data.dtype.names or ()
    missing = [c for c in ("t", "x_len", "y_len") if c not in names]
    if missing:
        raise ConfigError(f"--measured {path}: missing column(s) {', '.join(missing)}")
    cols = [c for c in AXES if c in names]
    if not all(np.all(np.isfinite(data[c])) for c in ("t", *cols)):
        raise ConfigError(f"--measured {path}: values must be finite numbers")
    if neg := [c for c in cols if np.any(data[c] < 0)]:
        raise ConfigError(f"--measured {path}: {neg[0]} has negative values (extents are lengths, >= 0)")
    t = data["t"]
    if len(t) < 2 or np.any(np.diff(t) <= 0) or t[0] < 0:
        raise ConfigError(f"--measured {path}: t must be >= 0 and strictly increasing (>= 2 rows)")
    return Measured(t=t, extents={c: data[c] for c in cols})


def parse_fit(item: str) -> tuple[str, float, float]:
    key, sep, raw = item.partition("=")
    try:
        lo, hi = (float(x) for x in raw.split(":"))
    except ValueError:
        raise ConfigError(f"--fit {item!r}: expected key.path=lo:hi") from None
    if not sep or not key or not lo < hi:
        raise ConfigError(f"--fit {item!r}: expected key.path=lo:hi with lo < hi")
    return key, lo, hi


class Objective:
    """Seed-averaged simulated extents at the measured times, as residuals."""

    def __init__(self, base: Scenario, names: list[str], measured: Measured, seeds: int,
                 t_max: float, arch: str = "cpu"):
        self.base, self.names, self.m, self.arch = base, names, measured, arch
        self.seeds = [member_seed(base.seed, i) for i in range(seeds)]
        self.t_max = t_max
        self.evaluations = 0

    def overrides(self, x) -> list[str]:
        return [f"{k}={float(v)!r}" for k, v in zip(self.names, x)]

    def simulate_seeds(self, x, seeds: list[int] | None = None) -> dict[str, np.ndarray]:
        """Each extent of each seed (default: the fit's), interpolated at all measured
        times: (seeds, times)."""
        from taichi_chaff.driver.runner import run_whole

        dt = self.base.time.dt_s
        step = max(1, int(round(float(np.min(np.diff(self.m.t))) / dt / 2))) * dt
        duration = float(np.ceil(self.m.t[-1] / step)) * step
        seeds = self.seeds if seeds is None else seeds
        out = {c: np.zeros((len(seeds), len(self.m.t))) for c in self.m.extents}
        for k, seed in enumerate(seeds):
            with warnings.catch_warnings():  # a grounded cloud's stop: interpolated as it lies
                warnings.simplefilter("ignore", RunWarning)
                res = run_whole(self.base, overrides=self.overrides(x) + [
                    f"seed={seed}", f"time.output_interval_s={step!r}", f"time.duration_s={duration!r}"],
                    arch=self.arch, keep_snapshots=False, plots=False)
            for c in out:
                out[c][k] = np.interp(self.m.t, res.extents["t"], res.extents[c])
        self.evaluations += 1
        return out

    def simulate(self, x) -> dict[str, np.ndarray]:
        """Mean over seeds of each extent at all measured times."""
        return {c: v.mean(axis=0) for c, v in self.simulate_seeds(x).items()}

    def relative(self, sim: dict[str, np.ndarray], mask=None) -> np.ndarray:
        """Residuals (simulated - measured) / measured of the selected times, axes joined
        along the last axis; ``sim`` holds (times,) or (seeds, times) arrays."""
        sel = self.m.t <= self.t_max if mask is None else mask
        ext = self.m.extents
        return np.concatenate([(sim[c][..., sel] - ext[c][sel]) / np.maximum(ext[c][sel], 1e-3)
                               for c in ext], axis=-1)

    def residuals(self, x, mask=None) -> np.ndarray:
        return self.relative(self.simulate(x), mask)


def parameter_std(jac: np.ndarray, fun: np.ndarray, seed_fun: np.ndarray, fit_seeds: int) -> np.ndarray:
    """1-sigma of least-squares parameters, linearised at the optimum (docs/calibration.md).

    The fit's error is A e, A = (J^T J)^-1 J^T, where e is the residual noise. A cloud's
    extents at successive times are strongly correlated (a cloud that is wide early stays
    wide), so e is not white: its covariance is taken as the seed-to-seed covariance C of
    one realisation's residuals (``seed_fun``: seeds x residuals) times (1 + 1/S), since
    the measured cloud is one realisation and the model the mean of S = ``fit_seeds``,
    plus white noise
    for the residual variance that the seed spread leaves unexplained. The sandwich
    A Cov(e) A^T is floored by the white-noise estimate s^2 (J^T J)^-1, which is large for
    a parameter the data cannot constrain (the sandwich alone would give it zero).
    """
    n, p = jac.shape
    jtj = jac.T @ jac
    inv = np.linalg.inv(jtj + 1e-9 * np.trace(jtj) * np.eye(p) + 1e-300)
    s2 = float(fun @ fun) / max(1, n - p)
    white = s2 * inv
    if seed_fun.shape[0] < 2:  # no seed spread to learn the correlation from
        return np.sqrt(np.maximum(np.diag(white), 0.0))
    cov_e = (1.0 + 1.0 / fit_seeds) * np.atleast_2d(np.cov(seed_fun, rowvar=False))
    cov_e += max(0.0, s2 - float(np.mean(np.diag(cov_e)))) * np.eye(n)
    a = inv @ jac.T
    sandwich = a @ cov_e @ a.T
    return np.sqrt(np.maximum(np.maximum(np.diag(sandwich), np.diag(white)), 0.0))


@dataclass
class Fit:
    """A calibration: the fitted ``names`` with their ``value`` and 1-sigma ``std`` within
    ``bounds``, the RMS relative error of the fitted (and held-out) times, the objective's
    ``evaluations`` and the ``simulated`` extents at the measured times."""

    names: list[str]
    value: np.ndarray
    std: np.ndarray
    bounds: list[tuple[float, float]]
    rms_fit: float
    rms_holdout: float | None
    evaluations: int
    simulated: dict[str, np.ndarray]


class _Shown:
    """The objective's residuals, each evaluation shown on ``display``: its number, its
    parameters, and the cost (least_squares' half sum of squares) of the last one and the best."""

    def __init__(self, obj: Objective, display: Display):
        self.obj, self.display, self.costs = obj, display, []

    def __call__(self, x) -> np.ndarray:
        params = ", ".join(f"{k}={v:.4g}" for k, v in zip(self.obj.names, x))
        last = f"; cost: last {self.costs[-1]:.4g}, best {min(self.costs):.4g}" if self.costs else ""
        self.display.status(f"evaluation {self.obj.evaluations + 1}: {params}{last}")
        r = self.obj.residuals(x)
        self.costs.append(0.5 * float(r @ r))
        return r


def calibrate(scenario, measured: str | Path, fit: list[str], seeds: int = 3, starts: int = 3,
              holdout_after: float | None = None, overrides: list[str] | None = None,
              arch: str = "cpu", spread_seeds: int = 16, quiet: bool = False) -> Fit:
    """Fit ``fit`` (``key=lo:hi``) to the measured extents with ``seeds`` seeds per
    evaluation; the residuals' seed-to-seed covariance for the uncertainties is taken
    from ``spread_seeds`` seeds at the optimum (the extents' seed noise is heavy-tailed,
    so a few seeds understate it). ``quiet``: no progress display."""
    check_counts(1, seeds=seeds, starts=starts, spread_seeds=spread_seeds)
    base = load_scenario(scenario, overrides)
    m = read_measured(measured)
    if m.t[-1] > base.time.duration_s + 1e-9:
        raise ConfigError(f"--measured {measured}: times up to {m.t[-1]:g} s, beyond the run's "
                          f"time.duration_s ({base.time.duration_s:g} s); set a longer duration")
    specs = [parse_fit(f) for f in fit]
    for key, lo, hi in specs:  # both bounds must give valid scenarios
        load_scenario(base, [f"{key}={lo!r}", f"{key}={hi!r}"])
    names = [k for k, _, _ in specs]
    lo = np.array([s[1] for s in specs])
    hi = np.array([s[2] for s in specs])
    t_max = holdout_after if holdout_after is not None else np.inf
    if np.sum(m.t <= t_max) < 1:
        raise ConfigError("--holdout-after: no measured times left to fit")
    obj = Objective(base, names, m, seeds, t_max, arch)
    x0s = qmc.scale(qmc.Sobol(len(names), seed=base.seed).random(starts), lo, hi)
    best = None
    with Display("starts", len(x0s), quiet) as display:
        shown = _Shown(obj, display)
        for x0 in x0s:
            r = least_squares(shown, x0, bounds=(lo, hi), diff_step=0.05,
                              x_scale=hi - lo, max_nfev=30)
            display.advance()
            if best is None or r.cost < best.cost:
                best = r
        display.status(f"at the optimum: {max(spread_seeds, seeds)} seeds for the uncertainties")
        sim = obj.simulate(best.x)
        spread = obj.simulate_seeds(best.x, [member_seed(base.seed, i)
                                             for i in range(max(spread_seeds, seeds))])
    std = parameter_std(best.jac, best.fun, obj.relative(spread), seeds)
    hold = None
    if holdout_after is not None and np.any(m.t > holdout_after):
        r_hold = obj.relative(sim, mask=m.t > holdout_after)
        hold = float(np.sqrt(np.mean(r_hold**2)))
    return Fit(names, best.x, std, list(zip(lo, hi)), float(np.sqrt(np.mean(best.fun**2))),
               hold, obj.evaluations, sim)


def write_outputs(fit: Fit, scenario, measured: str | Path, out: Path,
                  overrides: list[str] | None = None) -> None:
    """fitted scenario YAML, fit.csv, report.md and a plot of the fit."""
    out.mkdir(parents=True, exist_ok=True)
    m = read_measured(measured)
    fitted = load_scenario(scenario, list(overrides or []) +
                           [f"{k}={float(v)!r}" for k, v in zip(fit.names, fit.value)])
    with open_first(out / "fitted_scenario.yaml", encoding="utf-8") as fh:
        yaml.safe_dump(fitted.resolved(), fh, sort_keys=False)
    cols = list(m.extents)
    with open(out / "fit.csv", "w", encoding="utf-8") as fh:
        fh.write(",".join(["t"] + [f"{c}_measured" for c in cols] + [f"{c}_fit" for c in cols]) + "\n")
        for i, t in enumerate(m.t):
            fh.write(",".join(f"{v:.6g}" for v in [t] + [m.extents[c][i] for c in cols]
                              + [fit.simulated[c][i] for c in cols]) + "\n")
    lines = ["# Calibration report", "", f"Measured extents: `{measured}`", "",
             "| parameter | fitted | 1-sigma | bounds | constrained |", "|---|---|---|---|---|"]
    for k, v, s, (lo, hi) in zip(fit.names, fit.value, fit.std, fit.bounds):
        constrained = "yes" if s < 0.5 * (hi - lo) else "no"
        lines.append(f"| {k} | {v:.4g} | {s:.2g} | [{lo:g}, {hi:g}] | {constrained} |")
    lines += ["", f"RMS relative error of the fitted times: {100 * fit.rms_fit:.1f} %"]
    if fit.rms_holdout is not None:
        lines.append(f"RMS relative error of the held-out times: {100 * fit.rms_holdout:.1f} %")
    lines += [f"Objective evaluations: {fit.evaluations}", "", "![fit](fit.png)", ""]
    (out / "report.md").write_text("\n".join(lines), encoding="utf-8")
    (out / "fit.json").write_text(json.dumps({
        "names": fit.names, "value": fit.value.tolist(), "std": fit.std.tolist(),
        "rms_fit": fit.rms_fit, "rms_holdout": fit.rms_holdout}, indent=1))
    plot_fit(m.t, m.extents, fit.simulated, out / "fit.png")
