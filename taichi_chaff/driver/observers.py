"""The outputs of a run, one observer class each (docs/architecture.md, "Observers").

The driver makes every registered ``Output`` for a run (``make`` returns None where
it does not apply), visits the union of their ``steps`` in order and calls
``observe`` on each output due there, then ``close`` on all. A new output is one new
subclass here: defining it registers it. Outputs are made, observed and closed in
the order of their definition.

Files are flushed at every output time, so an interrupted run leaves a valid run
directory holding the times finished so far. Figures are drawn by a worker process
beside the run (``Run.figure_worker``), which the driver closes after the outputs; a figure
that fails there fails the run (docs/performance.md, "Outputs off the critical path").
"""

from __future__ import annotations

import csv
import datetime as dt
import json
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from taichi_chaff.driver.extents import COLUMNS, extents_row
from taichi_chaff.driver.figure_worker import FigureWorker
from taichi_chaff.driver.rundir import SNAPSHOT_FIELDS, provenance
from taichi_chaff.driver.schedule import Schedule
from taichi_chaff.errors import RunWarning
from taichi_chaff.heartbeat import Heartbeat, wanted
from taichi_chaff.outdir import open_first, taken
from taichi_chaff.physics.launcher import CloudState
from taichi_chaff.scenario.schema import Scenario


@dataclass
class Run:
    """What the outputs of one run see: its settings, and the results they collect."""

    scenario: Scenario
    schedule: Schedule
    out: Path | None  # run directory, or None for a run kept in memory only
    keep_snapshots: bool  # snapshots at the output times kept in the result
    progress: bool
    plots: bool
    arch: str = "cpu"
    threads: int | None = None
    rows: list[dict] = field(default_factory=list)  # extents rows at the output times
    snapshots: list[CloudState] = field(default_factory=list)
    snapshot_times: list[float] = field(default_factory=list)
    provenance: dict | None = None  # provenance.json, once written
    device: str = ""  # the arch Taichi runs on
    steps_done: int = 0
    started: dt.datetime = field(default_factory=lambda: dt.datetime.now(dt.timezone.utc))
    t0: float = field(default_factory=time.perf_counter)
    figures: FigureWorker | None = None  # figures drawn beside the run; the driver closes it last

    def figure_worker(self) -> FigureWorker:
        """The run's figure worker (driver/figure_worker.py), started by the first output that asks."""
        if self.figures is None:
            self.figures = FigureWorker()
        return self.figures

    @property
    def frames(self) -> dict[int, list[int]]:
        """Camera frames are rendered only into a run directory."""
        return self.schedule.frames if self.out is not None else {}


class Output:
    """One output of a run: due at ``steps``, ``observe``-d there, ``close``-d once."""

    registry: list[type[Output]] = []
    steps: frozenset[int] = frozenset()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        Output.registry.append(cls)

    @classmethod
    def check(cls, run: Run, state: CloudState) -> None:
        """Refuse bad input before anything is written (raise a UserError)."""

    @classmethod
    def make(cls, run: Run) -> Output | None:
        return cls(run)

    def observe(self, step: int, t: float, state: CloudState) -> None:
        pass

    def close(self, interrupted: bool) -> None:
        pass


class RunDirectory(Output):
    """The run directory itself: config.yaml and plots/ first, provenance.json last."""

    @classmethod
    def make(cls, run):
        return cls(run) if run.out is not None else None

    def __init__(self, run: Run):
        self.run = run
        if run.out.is_dir() and any(run.out.iterdir()):
            raise taken(run.out)
        with open_first(run.out / "config.yaml", encoding="utf-8") as fh:
            yaml.safe_dump(run.scenario.resolved(), fh, sort_keys=False)
        (run.out / "plots").mkdir()

    def close(self, interrupted):
        r = self.run
        now = dt.datetime.now(dt.timezone.utc)
        info = provenance(r.scenario.seed, r.device, r.threads, r.started, now,
                          time.perf_counter() - r.t0, r.steps_done, interrupted)
        with open(r.out / "provenance.json", "w", encoding="utf-8") as fh:
            json.dump(info, fh, indent=2)
        r.provenance = info


class Extents(Output):
    """Extents rows at the output times: into the result, and extents.csv."""

    def __init__(self, run: Run):
        self.run, self.steps = run, run.schedule.outputs
        self._fh = self._csv = None
        if run.out is not None:
            self._fh = open(run.out / "extents.csv", "w", newline="", encoding="utf-8")
            self._csv = csv.DictWriter(self._fh, fieldnames=COLUMNS)
            self._csv.writeheader()

    def observe(self, step, t, state):
        row = extents_row(t, state.pos, state.grounded)
        self.run.rows.append(row)
        if self._csv is not None:
            self._csv.writerow(row)
            self._fh.flush()

    def close(self, interrupted):
        if self._fh is not None:
            self._fh.close()


class KeptSnapshots(Output):
    """Cloud states at the output times, kept in the result."""

    @classmethod
    def make(cls, run):
        return cls(run) if run.keep_snapshots and run.scenario.output.snapshots else None

    def __init__(self, run: Run):
        self.run, self.steps = run, run.schedule.outputs

    def observe(self, step, t, state):
        self.run.snapshots.append(state)
        self.run.snapshot_times.append(t)


class SnapshotFile(Output):
    """snapshots.h5: a row at every output time and, with cameras, every frame time
    (so that ``taichi-chaff render`` can reproduce the frames)."""

    @classmethod
    def make(cls, run):
        return cls(run) if run.out is not None and run.scenario.output.snapshots else None

    def __init__(self, run: Run):
        import h5py

        self.steps = run.schedule.outputs | set(run.frames)
        n = run.scenario.chaff.count
        self._h5 = h5py.File(run.out / "snapshots.h5", "w")
        self._h5.attrs["config"] = yaml.safe_dump(run.scenario.resolved(), sort_keys=False)
        self._h5.create_dataset("t", shape=(0,), maxshape=(None,), dtype="f8")
        for name, shape in SNAPSHOT_FIELDS.items():
            dtype = "i1" if name == "grounded" else "f8"
            self._h5.create_dataset(name, shape=(0, n, *shape), maxshape=(None, n, *shape),
                                    chunks=(1, n, *shape), dtype=dtype)

    def observe(self, step, t, state):
        k = self._h5["t"].shape[0]
        self._h5["t"].resize((k + 1,))
        self._h5["t"][k] = t
        data = dict(pos=state.pos, vel=state.vel, triad=state.triad(), omega=state.omega,
                    grounded=state.grounded)
        for name, arr in data.items():
            ds = self._h5[name]
            ds.resize(k + 1, axis=0)
            ds[k] = arr
        self._h5.flush()

    def close(self, interrupted):
        self._h5.close()


class CameraFrames(Output):
    """frames/<camera>/: the thermal-imager frames at each camera's frame times."""

    @classmethod
    def check(cls, run, state):
        if run.frames:
            from taichi_chaff.render.renderer import check_cameras, check_views

            check_cameras(run.scenario)
            check_views(run.scenario, state.pos)

    @classmethod
    def make(cls, run):
        return cls(run) if run.frames else None

    def __init__(self, run: Run):
        from taichi_chaff.render.renderer import Renderer

        self.due, self.steps = run.frames, frozenset(run.frames) | {0}
        self.renderer = Renderer(run.scenario, arch=run.arch, threads=run.threads)
        self.writer = self.renderer.frame_writer(run.out / "frames")

    def observe(self, step, t, state):
        if step == 0:  # the frames before launch first, of the cloud still in the launcher
            for i, t_pre, counts in self.renderer.pre_launch(state.pos, state.triad()):
                self.writer.write(i, t_pre, counts)
        for i, counts in self.renderer.frames(state.pos, state.triad(), t, self.due.get(step, [])).items():
            self.writer.write(i, t, counts)

    def close(self, interrupted):
        self.writer.close()


class Intensity(Output):
    """intensity_<camera>.csv: the cloud's radiant intensity and foils detected at each
    camera's frame times, and plots/intensity.png (docs/rendering.md, "Radiant intensity")."""

    @classmethod
    def make(cls, run):
        return cls(run) if run.frames else None

    def __init__(self, run: Run):
        from taichi_chaff.render.renderer import INTENSITY_COLUMNS, Radiometry

        self.run, self.due, self.steps = run, run.frames, frozenset(run.frames)
        self.radiometry, self.columns = Radiometry(run.scenario), INTENSITY_COLUMNS
        names = [cam.name for cam in run.scenario.cameras]
        self.rows: dict[str, list[dict]] = {name: [] for name in names}
        self._fh = {name: open(run.out / f"intensity_{name}.csv", "w", newline="", encoding="utf-8")
                    for name in names}
        self._csv = {name: csv.DictWriter(fh, fieldnames=INTENSITY_COLUMNS) for name, fh in self._fh.items()}
        for w in self._csv.values():
            w.writeheader()

    def observe(self, step, t, state):
        triad = state.triad()
        for i in self.due[step]:
            name = self.run.scenario.cameras[i].name
            row = self.radiometry.intensity(i, state.pos, triad, t).row(t)
            self.rows[name].append(row)
            self._csv[name].writerow(row)
            self._fh[name].flush()

    def close(self, interrupted):
        for fh in self._fh.values():
            fh.close()
        for name, rows in self.rows.items():
            if rows and not any(row["in_view"] for row in rows):
                warnings.warn(f"camera {name}: no foil was in its field of view at any of its "
                              f"{len(rows)} frames (check its position_m and look_at_m)", RunWarning,
                              stacklevel=2)
        if self.run.plots and any(self.rows.values()):
            columns = {name: {c: [row[c] for row in rows] for c in self.columns}
                       for name, rows in self.rows.items()}
            self.run.figure_worker().submit("intensity_plot", columns,
                                          self.run.out / "plots" / "intensity.png")


class Progress(Output):
    """A progress bar on stderr, advanced at the output times; without a terminal, a plain
    line every 10 s (``taichi_chaff.heartbeat``)."""

    @classmethod
    def make(cls, run):
        return cls(run) if run.progress else None

    def __init__(self, run: Run):
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        self.steps = run.schedule.outputs
        self.duration = run.scenario.time.duration_s
        self.plain = Heartbeat("simulating") if wanted() else None
        self.bar = Progress(TextColumn("simulating"), BarColumn(),
                            TextColumn("{task.percentage:>5.1f}%"), TimeRemainingColumn(),
                            console=Console(stderr=True), disable=self.plain is not None)
        self.bar.start()
        self.total = max(run.schedule.last, 1)
        self.task = self.bar.add_task("run", total=self.total)
        self.observe(0, 0.0, None)

    def observe(self, step, t, state):
        self.bar.update(self.task, completed=step)
        if self.plain is not None:
            self.plain.status(f"t = {t:.3f} of {self.duration:g} s ({100.0 * step / self.total:.1f}%)")

    def close(self, interrupted):
        self.bar.stop()
        if self.plain is not None:
            self.plain.close()


class Plots(Output):
    """plots/: the cloud views at ``plots.run.VIEW_TIMES``, each handed to the figure worker as
    soon as its snapshot is taken, and the extents against time at the end.

    A view shows the snapshot nearest its time (the first of two equally near) among
    those of snapshots.h5, within their time span."""

    @classmethod
    def make(cls, run):
        return cls(run) if run.out is not None and run.plots else None

    def __init__(self, run: Run):
        from taichi_chaff.plots.run import VIEW_TIMES

        self.run, self.views = run, run.scenario.output.snapshots
        self.steps = run.schedule.outputs | set(run.frames) if self.views else frozenset()
        ground = run.scenario.ground
        self.ground = ground.height_m if ground.enabled else None
        self.nearest: dict[float, tuple[float, float, CloudState]] = {}  # (|t - view|, t, state)
        self.due = list(VIEW_TIMES)
        self.first = self.last = None
        self.worker = run.figure_worker()

    def _draw(self, view: float) -> None:
        from taichi_chaff.plots.run import view_path

        _, t, st = self.nearest.pop(view)
        self.worker.submit("cloud_views", st.pos, st.grounded, t, self.ground,
                           view_path(self.run.out / "plots", t))

    def observe(self, step, t, state):
        self.first = t if self.first is None else self.first
        self.last = t
        for view in list(self.due):
            d = abs(t - view)
            if view in self.nearest and self.nearest[view][0] <= d:  # moving away: final
                self.due.remove(view)
                self._draw(view)
            else:
                self.nearest[view] = (d, t, state)

    def close(self, interrupted):
        if self.last is not None:
            for view in self.due:
                if self.first - 1e-9 <= view <= self.last + 1e-9:
                    self._draw(view)
        if self.run.rows:
            self.worker.submit("run_extents_plot", self.run.out)


def is_finite(state: CloudState) -> bool:
    return bool(np.all(np.isfinite(state.pos)) and np.all(np.isfinite(state.vel)))
