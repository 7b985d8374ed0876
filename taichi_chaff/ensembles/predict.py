"""Prediction bands: an ensemble over a scenario's ``uncertainty:`` inputs (docs/prediction.md).

The members are a Latin hypercube over the inputs' quantiles (scipy.stats.qmc), drawn
from the master seed, each with its own seed from (master seed, index); they run on the
sweep's machinery (``ensembles.sweep.run_members``: Dask or serial, resume, retries), so the
bands repeat bit for bit whatever the worker count. Each member is one ordinary run
without a run directory; with cameras, it also gives the cloud's radiant intensity at
the output times (``Radiometry.intensity`` on its snapshots; no frames are rendered),
and with ``images`` the extents ``compare`` measures in each camera's frames, rendered
at the output times (``footage.simulated``).

Outputs: ``bands.csv`` (the 5/25/50/75/95 % quantiles over the members of every column
at every output time), ``members.nc``, ``sensitivity.csv`` (Spearman's rank correlation
and the first-order variance share of each input in each extent), ``bands.png`` and
``report.md``; with measured extents, their coverage by the 5-95 % band, the median's
error and each point's quantile.
"""

from __future__ import annotations

import csv
import os
import tempfile
import time
import warnings
from contextlib import nullcontext
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from taichi_chaff.driver.extents import COLUMNS
from taichi_chaff.ensembles.calibrate import Measured, read_measured
from taichi_chaff.ensembles.sweep import (
    ALIGNED,
    Member,
    MembersFailed,
    check_cluster,
    member_seed,
    merge,
    run_members,
    write_member,
)
from taichi_chaff.errors import ConfigError, RunWarning, check_counts
from taichi_chaff.outdir import check_output_dir
from taichi_chaff.plots.bands import plot_bands
from taichi_chaff.scenario.load import load_scenario
from taichi_chaff.scenario.schema import Scenario

QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
EXTENTS = ("x_len", "y_len", "z_len")  # the extents the report, the plot and the ranking show
MIN_MEMBERS = 2  # the fewest members that give a spread (the CLI's --members too)
ROUGH_BELOW = 20  # fewer members: the 5 and 95 % quantiles rest on one or two of them
DESIGN_STREAM = 0x5EED  # the design's random stream, apart from the members' seeds


@dataclass
class Comparison:
    """Measured extents against the band (docs/prediction.md, "Measured data")."""

    rows: list[dict]  # t, extent, measured, median, q05, q95, quantile, inside

    @property
    def coverage(self) -> float:
        """The share of measured points inside the 5-95 % band."""
        return float(np.mean([r["inside"] for r in self.rows]))

    def median_error(self, extent: str) -> float:
        """The RMS of median - measured over the points of ``extent`` (m)."""
        err = [r["median"] - r["measured"] for r in self.rows if r["extent"] == extent]
        return float(np.sqrt(np.mean(np.square(err))))


@dataclass
class Prediction:
    """The bands (``bands[column]``: quantile x time, quantiles ``QUANTILES``), the
    members' values (member x time) and inputs, and their rank correlations."""

    t: np.ndarray
    bands: dict[str, np.ndarray]
    values: dict[str, np.ndarray]
    inputs: dict[str, np.ndarray]
    seeds: np.ndarray
    wall_time_s: float = 0.0
    out: Path | None = None
    comparison: Comparison | None = None
    rho: dict[str, np.ndarray] = field(init=False)  # column -> input x time
    shares: dict[str, np.ndarray] = field(init=False)  # column -> input x time

    def __post_init__(self):
        self.rho = {c: sensitivity(self.inputs, v) for c, v in self.values.items()}
        self.shares = {c: first_order(self.inputs, v) for c, v in self.values.items()}

    @property
    def share_noise(self) -> float:
        """The sd of a first-order share of an input without effect, about 1/sqrt(n)."""
        return 1.0 / np.sqrt(len(self.seeds))

    def design_correlation(self) -> tuple[float, str, str]:
        """The largest |Spearman's rho| between two inputs over the members, and the two:
        an input correlated in the design with a strong one borrows its rho and share."""
        from scipy.stats import spearmanr

        keys = list(self.inputs)
        if len(keys) < 2:
            return 0.0, keys[0], keys[0]
        r = np.atleast_2d(spearmanr(np.column_stack([self.inputs[k] for k in keys])).statistic)
        np.fill_diagonal(r, 0.0)
        i, j = np.unravel_index(np.argmax(np.abs(r)), r.shape)
        return float(r[i, j]), keys[i], keys[j]

    def median(self, column: str) -> np.ndarray:
        return self.bands[column][QUANTILES.index(0.5)]

    def to_xarray(self):
        """An ``xarray.Dataset``: each column's band over (``quantile``, ``time``), its members'
        values as ``<column>_members`` over (``member``, ``time``), and the members' inputs
        and seeds over ``member``."""
        import xarray as xr

        data = {c: (("quantile", "time"), b) for c, b in self.bands.items()}
        data |= {f"{c}_members": (("member", "time"), v) for c, v in self.values.items()}
        coords = {"quantile": list(QUANTILES), "time": self.t, "seed": ("member", self.seeds)}
        coords |= {k: ("member", v) for k, v in self.inputs.items()}
        return xr.Dataset(data, coords=coords)

    def strongest(self, column: str, k: int = -1) -> tuple[str, float]:
        """The input of the largest |rank correlation| with ``column`` at time index ``k``."""
        keys = list(self.inputs)
        r = np.nan_to_num(self.rho[column][:, k])
        j = int(np.argmax(np.abs(r)))
        return keys[j], float(r[j])

    def compare(self, measured: Measured, camera: str | None = None) -> Comparison:
        """Each measured point against the members, interpolated to its time: against the
        cloud's extents, or with ``camera`` against the extents measured in that camera's
        rendered frames (``img_<camera>_*``, as footage measures them)."""
        rows = []
        for extent, meas in measured.extents.items():
            c = f"img_{camera}_{extent}" if camera else extent
            if c not in self.values:
                raise ConfigError(f"--measured-camera {camera}: the prediction has no {c} "
                                  "(a camera of the scenario, with --images; x_len and y_len only)")
            sim = np.array([np.interp(measured.t, self.t, v) for v in self.values[c]])  # member x point
            for j, (t, v) in enumerate(zip(measured.t, meas)):
                q = np.quantile(sim[:, j], QUANTILES)
                rank = (np.sum(sim[:, j] < v) + 0.5 * np.sum(sim[:, j] == v)) / len(sim)
                rows.append(dict(t=float(t), extent=c, measured=float(v), median=float(q[2]),
                                 q05=float(q[0]), q95=float(q[-1]), quantile=float(rank),
                                 inside=bool(q[0] <= v <= q[-1])))
        return Comparison(rows)


def sensitivity(inputs: dict[str, np.ndarray], values: np.ndarray) -> np.ndarray:
    """Spearman's rank correlation of each input with ``values`` (member x time) at each
    time; NaN where the values do not vary."""
    from scipy.stats import spearmanr

    out = np.full((len(inputs), values.shape[1]), np.nan)
    for j, x in enumerate(inputs.values()):
        for k in range(values.shape[1]):
            if np.ptp(values[:, k]) > 0 and np.ptp(x) > 0:
                out[j, k] = spearmanr(x, values[:, k]).statistic
    return out


def first_order(inputs: dict[str, np.ndarray], values: np.ndarray) -> np.ndarray:
    """First-order variance share Var(E[Y | X]) / Var(Y) of each input X in ``values`` Y
    (member x time) at each time: the lag-one autocorrelation of the values ordered by the
    input, the rank-based estimator of Gamboa, Gremaud, Klein & Lagnoux (Bernoulli 28
    (2022) 2345), after Chatterjee (J. Am. Stat. Assoc. 116 (2021) 2009). Neighbours in the
    input's order share its conditional mean; for an input without effect the estimate
    scatters about 0 by 1/sqrt(n) for n members (docs/prediction.md). NaN where the values
    do not vary."""
    out = np.full((len(inputs), values.shape[1]), np.nan)
    dev = values - values.mean(axis=0)
    var = np.mean(dev**2, axis=0)
    varies = np.ptp(values, axis=0) > 0
    for j, x in enumerate(inputs.values()):
        y = dev[np.argsort(x, kind="stable")]
        out[j, varies] = np.mean(y[:-1] * y[1:], axis=0)[varies] / var[varies]
    return out


def design(base: Scenario, n: int) -> list[Member]:
    """``n`` members: a Latin hypercube over the inputs' quantiles, from the master seed."""
    from scipy.stats import qmc

    entries = base.uncertainty
    if not entries:
        raise ConfigError("uncertainty: the scenario names no uncertain inputs (docs/prediction.md)")
    keys = [e.key for e in entries]
    if dup := sorted({k for k in keys if keys.count(k) > 1}):
        raise ConfigError(f"uncertainty: {dup[0]} is given twice")
    u = qmc.LatinHypercube(d=len(entries), rng=np.random.default_rng([base.seed, DESIGN_STREAM])).random(n)
    x = np.column_stack([e.ppf(u[:, j]) for j, e in enumerate(entries)])
    return [Member(i, tuple(f"{k}={float(v)!r}" for k, v in zip(keys, row)), member_seed(base.seed, i))
            for i, row in enumerate(x)]


def run_predict_member(base: dict, member: Member, out: str, arch: str = "cpu",
                       images: bool = False) -> int:
    """One member: its extents and, with cameras, the radiant intensity seen by each
    camera at the output times (and, with ``images``, the extents measured in its frames
    and of the foils it detects), written as ``members/<index>.csv``."""
    from taichi_chaff.driver.runner import run_whole

    cams = [c["name"] for c in base["cameras"]]
    sets = [*member.overrides, f"seed={member.seed}", *ALIGNED] + (["output.snapshots=true"] if cams else [])
    # a stopped member is not done: it raises, and runs again on resuming
    res = run_whole(base, overrides=sets, arch=arch, threads=1, keep_snapshots=bool(cams), plots=False)
    table = {c: res.extents[c] for c in COLUMNS}
    if cams:
        from taichi_chaff.render.renderer import Radiometry

        rad = Radiometry(res.scenario)
        for i, name in enumerate(cams):
            table[f"intensity_{name}"] = [rad.intensity(i, s.pos, s.triad(), t).row(t)["intensity_w_sr"]
                                          for t, s in zip(res.times, res.snapshots)]
    if images:  # at the output times where each camera takes a frame (docs/rendering.md)
        from taichi_chaff.driver.schedule import schedule
        from taichi_chaff.footage.simulated import image_extents

        due = schedule(res.scenario).frames
        at = [due.get(int(round(t / res.scenario.time.dt_s)), []) for t in res.times]
        table.update(image_extents(res.scenario, res.times, res.snapshots, at, arch, threads=1))
    write_member(out, member.index, table)
    return member.index


def predict(scenario=None, members: int = 32, out: str | Path | None = None,
            measured: str | Path | None = None, scheduler: str | None = None,
            workers: int | None = None, overrides: list[str] | None = None,
            connect_timeout: float = 5.0, progress: bool = True, quiet: bool = False,
            arch: str = "cpu", images: bool = False,
            measured_camera: str | None = None) -> Prediction:
    """The prediction band of ``scenario`` (as ``run`` takes it) over its ``uncertainty:``.

    With ``out`` the members, bands, plot and report are written there (a stopped
    prediction resumes in its own); without, the members run in a temporary directory
    and only the returned ``Prediction`` remains. ``workers=0`` runs serially.
    ``images``: each member's camera frames at the output times are rendered and
    measured as ``compare`` measures footage (columns ``img_<camera>_*``, and
    ``pos_<camera>_*`` of the foils they detect; docs/prediction.md). ``measured_camera``:
    the ``measured`` extents are compared with that camera's image-based bands.
    """
    check_counts(MIN_MEMBERS, members=members)
    check_cluster(workers, connect_timeout)
    meas = read_measured(measured) if measured is not None else None
    base = load_scenario(scenario, overrides)
    if images and not base.cameras:
        raise ConfigError("--images: the scenario has no cameras to render")
    if measured_camera is not None:
        names = [c.name for c in base.cameras]
        if meas is None or not images:
            raise ConfigError("--measured-camera: needs --measured and --images")
        if measured_camera not in names:
            raise ConfigError(f"--measured-camera {measured_camera}: not a camera of the "
                              f"scenario ({', '.join(names)})")
    if meas is not None and meas.t[-1] > base.time.duration_s + 1e-9:
        raise ConfigError(f"--measured {measured}: times beyond time.duration_s ({base.time.duration_s} s)")
    if members < ROUGH_BELOW:
        warnings.warn(f"--members {members}: a 5-95 % band from fewer than {ROUGH_BELOW} members is "
                      "rough (its outer quantiles rest on one or two members)", RunWarning, stacklevel=2)
    plan = design(base, members)
    with nullcontext(out) if out is not None else tempfile.TemporaryDirectory() as where:
        where = check_output_dir(where, resume="manifest.json")
        start = time.perf_counter()
        failed = run_members(base, plan, where, {"scenario": base.resolved(), "images": images},
                             scheduler, workers, connect_timeout, progress, quiet, arch,
                             task=partial(run_predict_member, images=images), label="predict")
        pred = _bands(merge(where, plan, "members.nc"), time.perf_counter() - start)
        if meas is not None:
            pred.comparison = pred.compare(meas, measured_camera)
        if out is not None:
            pred.out = where
            write_outputs(pred, base, where, members, workers, scheduler)
    if failed:
        raise MembersFailed(Path(out or "."), failed, len(plan), "members.nc")
    return pred


def _bands(path: Path, wall: float) -> Prediction:
    import xarray as xr

    ds = xr.load_dataset(path, engine="h5netcdf")
    values = {c: ds[c].values for c in ds.data_vars}
    inputs = {k: ds[k].values for k in ds.coords if k not in ("member", "time", "seed")}
    bands = {c: np.quantile(v, QUANTILES, axis=0) for c, v in values.items()}
    return Prediction(ds["time"].values, bands, values, inputs, ds["seed"].values, wall)


def _shown(pred: Prediction) -> list[str]:
    """The columns the report and the plot show: the extents, then the intensities."""
    return [*EXTENTS, *(c for c in pred.values if c.startswith("intensity_"))]


def _imaged(pred: Prediction) -> list[str]:
    """The image-based extents (``img_<camera>_<measure>``), with ``images``."""
    return [c for c in pred.values if c.startswith("img_")]


def _plotted(pred: Prediction) -> list[list[str]]:
    """The rows of the plot: the shown columns; with images, the image-based envelopes."""
    return [_shown(pred)] + [[c for c in _imaged(pred) if c.endswith("_len")]] * bool(_imaged(pred))


def write_outputs(pred: Prediction, base: Scenario, out: Path, members: int,
                  workers: int | None, scheduler: str | None) -> None:
    """bands.csv, sensitivity.csv, bands.png and report.md (and comparison.csv)."""
    with open(out / "bands.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["t", *(f"{c}_q{round(q * 100):02d}" for c in pred.bands for q in QUANTILES)])
        w.writerows(zip(pred.t, *(b for c in pred.bands for b in pred.bands[c])))
    with open(out / "sensitivity.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "column", "input", "spearman_rho", "first_order"])
        for c in _shown(pred) + _imaged(pred):
            for j, key in enumerate(pred.inputs):
                w.writerows((t, c, key, r, s) for t, r, s in zip(pred.t, pred.rho[c][j], pred.shares[c][j]))
    if pred.comparison is not None:
        rows = pred.comparison.rows
        with open(out / "comparison.csv", "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    plot_bands(pred, _plotted(pred), out / "bands.png", base.name)
    cluster = (f"a LocalCluster of {workers} single-threaded workers" if workers else
               f"a LocalCluster of one single-threaded worker per core ({os.cpu_count()})")
    where = scheduler or ("one process, serially" if workers == 0 else cluster)
    (out / "report.md").write_text(report(pred, base, members, where), encoding="utf-8")


def _band_cell(pred: Prediction, c: str, k: int) -> str:
    b = pred.bands[c][:, k]
    return f"{b[2]:.3g} [{b[0]:.3g}, {b[4]:.3g}]"


def _band_table(pred: Prediction, cols: list[str]) -> list[str]:
    """Markdown rows: median [5 %, 95 %] of ``cols`` at every output time."""
    return (["| t (s) | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
            + [f"| {t:.3g} | " + " | ".join(_band_cell(pred, c, k) for c in cols) + " |"
               for k, t in enumerate(pred.t)])


def _input_table(pred: Prediction, cols: list[str], table: dict[str, np.ndarray], last: str,
                 tail) -> list[str]:
    """Markdown rows: each column's figure per input at the last time, then the column
    ``last``, ``tail(column, figures)``."""
    keys = list(pred.inputs)
    rows = ["| | " + " | ".join(f"`{k}`" for k in keys) + f" | {last} |", "|---" * (len(keys) + 2) + "|"]
    for c in cols:
        v = table[c][:, -1]
        rows.append(f"| {c} | " + " | ".join(f"{x:+.2f}" for x in v) + f" | {tail(c, v)} |")
    return rows


def _strongest_cell(pred: Prediction, c: str) -> str:
    key, r = pred.strongest(c)
    return f"`{key}` ({r:+.2f})"


def measurement_error(pred: Prediction, column: str) -> float:
    """Median over the times of |image-based median / position-based median - 1| of an
    ``img_`` column: the measurement's own error (docs/compare.md, "Round trip")."""
    img, pos = pred.median(column), pred.median("pos_" + column[4:])
    ok = np.isfinite(img) & (pos > 0)
    return float(np.median(np.abs(img[ok] / pos[ok] - 1))) if ok.any() else np.nan


def report(pred: Prediction, base: Scenario, members: int, where: str) -> str:
    cols = _shown(pred) + [c for c in _imaged(pred) if c.endswith("_len")]
    t_last = f"t = {pred.t[-1]:.3g} s"
    lines = [f"# Prediction band: {base.name}", "",
             f"{members} members (Latin hypercube over the inputs below, seed {base.seed}), "
             f"run on {where}; wall time of the members run by this call: {pred.wall_time_s:.1f} s.", "",
             "## Inputs", "", "| key | distribution | source |", "|---|---|---|"]
    for e in base.uncertainty:
        params = ", ".join(f"{p}={getattr(e, p):g}" for p in ("low", "high", "mean", "sd", "median", "sigma")
                           if getattr(e, p) is not None)
        lines.append(f"| `{e.key}` | {e.dist}({params}) | {e.source} |")
    lines += ["", "## Bands: median [5 %, 95 %]", "", *_band_table(pred, _shown(pred))]
    if imaged := _imaged(pred):
        lines += ["", "## Image-based extents: median [5 %, 95 %]", "",
                  "Each member's camera frames at the output times, rendered and measured as "
                  "`compare` measures footage at its defaults (m at the launch point's range; "
                  "`pos_*` in bands.csv: the foils each frame detects, from their positions).", "",
                  *_band_table(pred, imaged), "",
                  "Median over the times of |image / positions - 1| of the medians: "
                  + ", ".join(f"{c} {measurement_error(pred, c):.1%}" for c in imaged) + "."]
    lines += ["", f"## Which input moves each extent most (Spearman's rho, {t_last})", "",
              *_input_table(pred, cols, pred.rho, "strongest", lambda c, _: _strongest_cell(pred, c)), "",
              "Largest rank correlation between two inputs in the design: {:+.2f} (`{}`, `{}`); an "
              "input correlated with a strong one borrows its rho and share."
              .format(*pred.design_correlation()), "",
              f"## First-order variance shares ({t_last})", "",
              "Var(E[extent | input]) / Var(extent), the rank-based estimate from the same members "
              f"(docs/prediction.md); an input without effect scatters about 0 by +-{pred.share_noise:.2f} "
              f"(1/sqrt({len(pred.seeds)})). 1 - sum: interactions, the foils' own random draws and the "
              "estimate's noise.", "",
              *_input_table(pred, cols, pred.shares, "sum", lambda _, v: f"{np.nansum(v):.2f}")]
    if (cmp := pred.comparison) is not None:
        extents = list(dict.fromkeys(r["extent"] for r in cmp.rows))
        lines += ["", "## Measured", "",
                  f"Coverage: {cmp.coverage:.0%} of {len(cmp.rows)} measured points inside the 5-95 % band.",
                  "", "RMS error of the median: "
                  + ", ".join(f"{c} {cmp.median_error(c):.3g} m" for c in extents) + ".", "",
                  "| t (s) | extent | measured (m) | median (m) | 5-95 % (m) | quantile |",
                  "|---|---|---|---|---|---|"]
        lines += [f"| {r['t']:.3g} | {r['extent']} | {r['measured']:.3g} | {r['median']:.3g} | "
                  f"{r['q05']:.3g} - {r['q95']:.3g} | {r['quantile']:.2f} |" for r in cmp.rows]
    return "\n".join(lines) + "\n"
