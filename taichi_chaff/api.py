"""The public Python API: each command of the CLI as a function with keyword arguments,
and ``open_run``. A scenario is a YAML path, the name of a shipped one
(``"aircraft_0p8ma"``), a dict laid over the embedded sled scenario, a ``Scenario``, or
None for the sled scenario itself. Every function is quiet unless ``progress=True``."""

from __future__ import annotations

import os
from pathlib import Path

from taichi_chaff.driver.result import RunResult, open_run
from taichi_chaff.ensembles.calibrate import Fit
from taichi_chaff.ensembles.predict import Prediction

PathLike = str | os.PathLike


def run(scenario=None, *, out_dir: PathLike | None = None, overrides: list[str] | None = None,
        seed: int | None = None, arch: str = "cpu", threads: int | None = None,
        keep_snapshots: bool | None = None, plots: bool = True, progress: bool = False) -> RunResult:
    """Simulate ``scenario``, as ``taichi-chaff run``.

    ``out_dir``: also write a run directory there (new or empty). ``overrides``:
    ``key.path=value`` strings, as ``--set``; ``seed``: the scenario's seed. ``arch``:
    ``cpu``, ``cuda``, ``vulkan`` or ``auto``; ``threads``: CPU threads (default all).
    ``keep_snapshots``: keep the cloud states at the output times in the result (default:
    only without ``out_dir``; ``open_run`` reads them back from the directory). ``plots``:
    draw plots/ in the run directory. Returns a ``RunResult``.
    """
    from taichi_chaff.driver.runner import run as _run

    sets = [*(overrides or []), *([f"seed={seed}"] if seed is not None else [])]
    return _run(scenario, out_dir=out_dir, arch=arch, threads=threads, progress=progress,
                overrides=sets, keep_snapshots=keep_snapshots, plots=plots)


def predict(scenario=None, *, members: int = 32, out_dir: PathLike | None = None,
            measured: PathLike | None = None, overrides: list[str] | None = None,
            images: bool = False, measured_camera: str | None = None, workers: int | None = 0,
            scheduler: str | None = None, connect_timeout: float = 5.0, arch: str = "cpu",
            progress: bool = False) -> Prediction:
    """The prediction band of ``scenario`` over its ``uncertainty:`` inputs, as
    ``taichi-chaff predict``: ``members`` runs (>= 2; below 20 a ``RunWarning`` says the
    5-95 % band is rough).

    ``out_dir``: also write bands.csv, members.nc, bands.png and report.md there (a
    stopped prediction resumes in its own). ``measured``: a CSV of ``t, x_len, y_len[,
    z_len]`` to compare with the band; ``images`` and ``measured_camera`` as the CLI's
    options. ``workers``: 0 (default) runs the members one after the other here, None a
    LocalCluster of one worker per core, K that many; ``scheduler``: a ``tcp://host:port``
    of a Dask scheduler. Returns a ``Prediction`` (``.to_xarray()``: the bands over a
    named ``quantile`` axis).
    """
    from taichi_chaff.ensembles.predict import predict as _predict

    return _predict(scenario, members=members, out=out_dir, measured=measured, scheduler=scheduler,
                    workers=workers, overrides=overrides, connect_timeout=connect_timeout,
                    progress=progress, quiet=not progress, arch=arch, images=images,
                    measured_camera=measured_camera)


def sweep(scenario=None, *, vary: list[str], seeds: int = 1, out_dir: PathLike = "sweep",
          overrides: list[str] | None = None, workers: int | None = 0, scheduler: str | None = None,
          connect_timeout: float = 5.0, arch: str = "cpu", progress: bool = False):
    """A parameter grid times ``seeds`` members, as ``taichi-chaff sweep``.

    ``vary``: ``key.path=v1,v2,...`` or ``key.path=lo:hi:n`` strings (the grid of all
    their combinations); ``overrides`` apply before them. The members are written to
    ``out_dir`` (a stopped sweep resumes there). ``workers`` and ``scheduler`` as for
    ``predict``. Returns the merged ``xarray.Dataset`` (member x time) of sweep.nc.
    """
    import xarray as xr

    from taichi_chaff.ensembles.sweep import sweep as _sweep

    out = _sweep(scenario, vary, seeds=seeds, out=out_dir, scheduler=scheduler, workers=workers,
                 progress=progress, arch=arch, overrides=overrides, connect_timeout=connect_timeout,
                 quiet=not progress)
    return xr.load_dataset(Path(out) / "sweep.nc", engine="h5netcdf")


def calibrate(scenario=None, *, measured: PathLike, fit: list[str], seeds: int = 3,
              starts: int = 3, holdout_after: float | None = None,
              overrides: list[str] | None = None, out_dir: PathLike | None = None,
              arch: str = "cpu", progress: bool = False) -> Fit:
    """Fit scenario values to measured extents, as ``taichi-chaff calibrate``.

    ``measured``: a CSV of ``t, x_len, y_len[, z_len]`` within the run's duration;
    ``fit``: ``key.path=lo:hi`` strings; ``seeds`` averaged at each evaluation, from
    ``starts`` starting points; ``holdout_after``: fit the times up to it only. With
    ``out_dir`` (new or empty) the fitted scenario, fit.csv, report.md and fit.png are
    written there. Returns a ``Fit`` (``names``, ``value``, ``std``, ``rms_fit``, ...).
    """
    from taichi_chaff.ensembles.calibrate import calibrate as _calibrate
    from taichi_chaff.ensembles.calibrate import write_outputs
    from taichi_chaff.outdir import check_output_dir

    if out_dir is not None:
        check_output_dir(out_dir)
    result = _calibrate(scenario, measured, fit, seeds=seeds, starts=starts,
                        holdout_after=holdout_after, overrides=overrides, arch=arch, quiet=not progress)
    if out_dir is not None:
        write_outputs(result, scenario, measured, Path(out_dir), overrides=overrides)
    return result


def compare(footage: PathLike, *, camera: PathLike, run_dir: PathLike | None = None,
            out_dir: PathLike = "compare", intensity: bool = False, arch: str = "cpu") -> Path:
    """Measure the cloud in test footage (a video, a folder of frames or a .npy stack), as
    ``taichi-chaff compare``, with the camera description YAML ``camera``; with
    ``run_dir``, the run's snapshots rendered through the same camera too. Writes
    compare.csv, extents.png, montage.png and report.md to ``out_dir`` (new or empty) and
    returns it."""
    from taichi_chaff.footage.compare import compare as _compare
    from taichi_chaff.outdir import check_output_dir

    check_output_dir(out_dir)
    return _compare(footage, camera, out=out_dir, run_dir=run_dir, arch=arch, intensity=intensity)


def render(run_dir: PathLike, *, camera: str | None = None, out_dir: PathLike | None = None,
           arch: str = "cpu", threads: int | None = None) -> int:
    """Re-render a finished run's camera frames from its snapshots, bit for bit, as
    ``taichi-chaff render``: ``camera`` only (default all), into ``out_dir``/frames
    (default: the run's own, replaced only once the new frames are all written). Returns
    the number of frames written."""
    from taichi_chaff.driver.rerender import render_run

    return render_run(run_dir, camera=camera, arch=arch, threads=threads, out_dir=out_dir)


__all__ = ["Fit", "Prediction", "RunResult", "calibrate", "compare", "open_run", "predict",
           "render", "run", "sweep"]
