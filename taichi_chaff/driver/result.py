"""The result of a run, as ``run`` returns it or as ``open_run`` reads it back from a run
directory: extents, snapshots with their times, intensity per camera, frame paths,
config and provenance; as pandas or xarray tables, and its figures."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from taichi_chaff.driver.extents import COLUMNS, read_columns
from taichi_chaff.errors import ConfigError
from taichi_chaff.physics.launcher import CloudState
from taichi_chaff.scenario.load import load_scenario
from taichi_chaff.scenario.schema import Scenario


@dataclass
class RunResult:
    """One run. ``extents``: the columns of extents.csv (one entry per output time);
    ``snapshots``: cloud states at ``snapshot_times``; ``intensity[camera]``: the columns of
    intensity_<camera>.csv; ``frames[camera]``: the frame files in order; ``provenance``:
    provenance.json (None for a run kept in memory only)."""

    scenario: Scenario
    extents: dict[str, np.ndarray]
    snapshots: list[CloudState] = field(default_factory=list)
    run_dir: Path | None = None
    interrupted: bool = False
    wall_time_s: float = 0.0
    snapshot_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    intensity: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    frames: dict[str, list[Path]] = field(default_factory=dict)
    provenance: dict | None = None

    @property
    def times(self) -> np.ndarray:
        """The output times (s)."""
        return self.extents["t"]

    @property
    def config(self) -> dict:
        """The fully resolved scenario, as config.yaml holds it."""
        return self.scenario.resolved()

    def at(self, t: float) -> dict[str, float]:
        """Extents row nearest to time t."""
        k = int(np.argmin(np.abs(self.times - t)))
        return {c: float(self.extents[c][k]) for c in COLUMNS}

    def snapshot(self, t: float) -> tuple[float, CloudState]:
        """The snapshot nearest to time ``t`` and its time."""
        if not self.snapshots:
            raise ConfigError("no snapshots in this result: run with keep_snapshots=True, or "
                              "open_run a run directory that has snapshots.h5")
        k = int(np.argmin(np.abs(self.snapshot_times - t)))
        return float(self.snapshot_times[k]), self.snapshots[k]

    def to_pandas(self):
        """The extents as a ``pandas.DataFrame`` indexed by ``t`` (s)."""
        import pandas as pd

        return pd.DataFrame({c: self.extents[c] for c in COLUMNS}).set_index("t")

    def to_xarray(self):
        """An ``xarray.Dataset``: the extents over ``time``; with snapshots, ``pos``, ``vel``
        and ``grounded`` over (``snapshot_time``, ``chaff``[, ``axis``]); each camera's
        intensity columns as ``<column>_<camera>`` over ``time_<camera>``."""
        import xarray as xr

        data = {c: ("time", self.extents[c]) for c in COLUMNS if c != "t"}
        coords = {"time": self.times}
        if self.snapshots:
            coords |= {"snapshot_time": self.snapshot_times, "axis": list("xyz")}
            for name in ("pos", "vel"):
                data[name] = (("snapshot_time", "chaff", "axis"),
                              np.stack([getattr(s, name) for s in self.snapshots]))
            data["grounded"] = (("snapshot_time", "chaff"), np.stack([s.grounded for s in self.snapshots]))
        for cam, cols in self.intensity.items():
            coords[f"time_{cam}"] = cols["t"]
            data |= {f"{c}_{cam}": (f"time_{cam}", v) for c, v in cols.items() if c != "t"}
        ds = xr.Dataset(data, coords=coords, attrs={"scenario": self.scenario.name,
                                                     "seed": self.scenario.seed})
        ds["time"].attrs["units"] = "s"
        return ds

    def plot_extents(self):
        """A matplotlib figure of the extents against time."""
        from taichi_chaff.plots.run import extents_figure

        return extents_figure(self.extents)

    def plot_cloud(self, t: float):
        """A matplotlib figure of the cloud (side, top, front views) at the snapshot nearest ``t``."""
        from taichi_chaff.plots.run import cloud_figure

        ts, st = self.snapshot(t)
        ground = self.scenario.ground
        return cloud_figure(st.pos, st.grounded, ts, ground.height_m if ground.enabled else None)

    def plot_intensity(self):
        """A matplotlib figure of each camera's radiant intensity and foils detected."""
        from taichi_chaff.plots.run import intensity_figure

        if not self.intensity:
            raise ConfigError("no intensity in this result: the run had no cameras or no run directory")
        return intensity_figure(self.intensity)


def read_outputs(run_dir: Path, sc: Scenario) -> tuple[dict, dict]:
    """The intensity columns and the frame files of each camera in ``run_dir``."""
    intensity, frames = {}, {}
    for cam in sc.cameras:
        path = run_dir / f"intensity_{cam.name}.csv"
        if path.is_file():
            intensity[cam.name] = read_columns(path)
        folder = run_dir / "frames" / cam.name
        if folder.is_dir():
            frames[cam.name] = sorted(folder.glob("frame_*.png"))
    return intensity, frames


def read_snapshots(h5: Path) -> tuple[np.ndarray, list[CloudState]]:
    """The times and cloud states of snapshots.h5 (attitudes from the stored triads)."""
    import h5py
    from scipy.spatial.transform import Rotation

    try:
        with h5py.File(h5, "r") as f:
            t = f["t"][:]
            states = [CloudState(pos=f["pos"][k], vel=f["vel"][k],
                                 quat=Rotation.from_matrix(f["triad"][k]).as_quat(),
                                 omega=f["omega"][k], grounded=f["grounded"][k].astype(np.int32))
                      for k in range(len(t))]
    except (OSError, KeyError, ValueError) as exc:
        raise ConfigError(f"{h5}: cannot read the snapshots ({str(exc).splitlines()[0]})") from None
    return t, states


def open_run(run_dir: str | Path, snapshots: bool = True) -> RunResult:
    """The ``RunResult`` of a run directory, as the run returned it (with its snapshots,
    all of snapshots.h5's rows, unless ``snapshots`` is False)."""
    run_dir = Path(run_dir)
    cfg, ext = run_dir / "config.yaml", run_dir / "extents.csv"
    if not cfg.is_file() or not ext.is_file():
        raise ConfigError(f"{run_dir}: not a run directory (no config.yaml or extents.csv)")
    sc = load_scenario(cfg)
    extents = read_columns(ext)
    t, states = (read_snapshots(run_dir / "snapshots.h5")
                 if snapshots and (run_dir / "snapshots.h5").is_file() else (np.zeros(0), []))
    intensity, frames = read_outputs(run_dir, sc)
    prov_path = run_dir / "provenance.json"
    prov = json.loads(prov_path.read_text()) if prov_path.is_file() else None
    return RunResult(sc, extents, states, run_dir, bool(prov and prov["interrupted"]),
                     float(prov["wall_time_s"]) if prov else 0.0, t, intensity, frames, prov)
