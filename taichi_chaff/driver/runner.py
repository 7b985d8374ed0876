"""Run a scenario: the step loop, which visits the steps its outputs are due at
(``driver.observers``), and the result."""

from __future__ import annotations

import os
import signal
import threading
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from taichi_chaff.driver.extents import COLUMNS
from taichi_chaff.driver.observers import Output, Run, is_finite
from taichi_chaff.driver.resources import check_resources
from taichi_chaff.driver.result import RunResult, read_outputs
from taichi_chaff.driver.schedule import schedule
from taichi_chaff.errors import RunWarning
from taichi_chaff.physics.launcher import CloudState
from taichi_chaff.physics.packets import launch
from taichi_chaff.physics.solver import Simulation
from taichi_chaff.scenario.load import load_scenario
from taichi_chaff.scenario.schema import Scenario


def run(scenario=None, out_dir: str | os.PathLike | None = None, arch: str = "cpu",
        threads: int | None = None, progress: bool = False, overrides: list[str] | None = None,
        keep_snapshots: bool | None = None, plots: bool = True) -> RunResult:
    """Simulate ``scenario`` (path, Scenario, None = embedded sled default, or a dict over it).

    With ``out_dir`` a run directory is written there; snapshots are kept in the
    result when ``keep_snapshots`` (default: only when no directory is written).
    """
    sc = load_scenario(scenario, overrides)
    keep = (out_dir is None) if keep_snapshots is None else keep_snapshots
    out = Path(out_dir) if out_dir is not None else None
    r = Run(sc, schedule(sc), out, keep, progress, plots, arch, threads)
    visits = r.schedule.outputs | set(r.frames)
    check_resources(sc, out, keep and sc.output.snapshots, len(visits))
    start, packets = launch(sc)
    for kind in Output.registry:
        kind.check(r, start)
    sim = Simulation(sc, arch=arch, threads=threads, state=start, layout=packets)
    r.device = sim.arch
    outputs = []
    interrupted = False
    try:
        for kind in Output.registry:
            if (o := kind.make(r)) is not None:
                outputs.append(o)
        for step in sorted(set().union(*(o.steps for o in outputs))):
            sim.advance(step - sim.steps)
            r.steps_done = sim.steps
            st = sim.state()
            if not is_finite(st):
                raise FloatingPointError(f"non-finite chaff state at t = {sim.time:.4f} s "
                                         "(reduce time.dt_s or raise rotation.substeps)")
            with _stops_deferred():  # every output gets this time, or none
                for o in outputs:
                    if step in o.steps:
                        o.observe(step, sim.time, st)
            if _all_grounded(sc, r, step, st):
                warnings.warn(f"the whole cloud is on the ground at t = {sim.time:.3f} s: the run "
                              "stopped there (time.stop_when_grounded)", RunWarning, stacklevel=2)
                break
    except KeyboardInterrupt:
        interrupted = True
    finally:
        sim.close()
        _close_all(outputs, interrupted, r)
    ext = {c: np.array([row[c] for row in r.rows]) for c in COLUMNS}
    intensity, frames = read_outputs(out, sc) if out is not None else ({}, {})
    return RunResult(sc, ext, r.snapshots, out, interrupted, time.perf_counter() - r.t0,
                     np.array(r.snapshot_times), intensity, frames, r.provenance)


STOPS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))


@contextmanager
def _stops_deferred() -> Iterator[None]:
    """A stop signal (Ctrl-C, SIGTERM, SIGHUP) that arrives in the block takes effect at its
    end, raised again with the handlers as they were (in the main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {s: signal.signal(s, lambda signum, frame: caught.append(signum)) for s in STOPS
                if signal.getsignal(s) not in (signal.SIG_IGN, None)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    for s in dict.fromkeys(caught):
        signal.raise_signal(s)


def _all_grounded(sc: Scenario, r: Run, step: int, st: CloudState) -> bool:
    """Whether the run stops early at ``step``: an output time before the last, with
    ``time.stop_when_grounded`` and every foil on the ground."""
    return (sc.time.stop_when_grounded and sc.ground.enabled and step in r.schedule.outputs
            and step < r.schedule.last and bool(np.all(st.grounded)))


def run_whole(scenario=None, **kwargs) -> RunResult:
    """``run`` for the callers that need every output time (a member, a fit's evaluation,
    a validation run): a stopped run raises KeyboardInterrupt instead of returning."""
    res = run(scenario, **kwargs)
    if res.interrupted:
        raise KeyboardInterrupt
    return res


def _close_all(outputs: list[Output], interrupted: bool, r: Run) -> None:
    """Close every output, in order, even if one fails, then wait for the figure worker;
    then raise the first failure."""
    failure = None
    for o in outputs:
        try:
            o.close(interrupted)
        except Exception as exc:  # noqa: BLE001 - re-raised below, after the others closed
            failure = failure or exc
    if r.figures is not None:
        try:
            r.figures.close()
        except Exception as exc:  # noqa: BLE001 - re-raised below
            failure = failure or exc
    if failure is not None:
        raise failure
