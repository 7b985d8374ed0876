"""Parameter grids and Monte Carlo ensembles, serially or on Dask distributed.

Every member is (overrides, seed); its seed comes from (master seed, member
index) alone, so a sweep gives the same members serially, on a LocalCluster and
on a remote cluster. Each member writes ``members/<index>.csv`` when done, so a
stopped sweep resumes without redoing them; the merged dataset is ``sweep.nc``.

A member that raises, or whose worker process dies, runs once more (a remote
scheduler retries a dead worker's member as its ``allowed-failures`` says). One that
fails again is named in one line on stderr and left out; once the others are written,
the sweep raises ``MembersFailed`` (the CLI's exit code 1). A ``--scheduler`` that does
not answer within the connect timeout (5 s) is a ``UserError`` before anything is
written. On Ctrl-C, the LocalCluster's workers (which ignore SIGINT) are closed quietly;
the members already written stay for the rerun.
"""

from __future__ import annotations

import csv
import datetime as dt
import itertools
import json
import logging
import multiprocessing
import os
import signal
import sys
import threading
import time
from contextlib import ExitStack, contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from taichi_chaff.driver.extents import COLUMNS, read_columns
from taichi_chaff.errors import ConfigError, UserError, check_counts, check_positive
from taichi_chaff.outdir import check_output_dir, open_first
from taichi_chaff.progress import Display
from taichi_chaff.scenario.load import key_takes_integers, load_scenario, load_yaml
from taichi_chaff.scenario.schema import Scenario

# The scheduler of a LocalCluster gives a member whose worker died one more try (as
# ``retries=1`` does one that raised), and hands each worker one member at a time, so
# that a worker's death counts against its own member only.
LOCAL_SCHEDULER = {"distributed.scheduler.allowed-failures": 1,
                   "distributed.scheduler.worker-saturation": 1.0}
# Members run to the end, so that their extents share the output times of the merged set.
ALIGNED = ("time.stop_when_grounded=false",)
FORKSERVER = {"distributed.worker.multiprocessing-method": "forkserver"}


@dataclass(frozen=True)
class Member:
    index: int
    overrides: tuple[str, ...]
    seed: int


def parse_vary(item: str) -> tuple[str, list]:
    """``key.path=v1,v2,...`` or ``key.path=lo:hi:n`` (n values, linear)."""
    key, sep, raw = item.partition("=")
    if not sep or not key or not raw:
        raise ConfigError(f"--vary {item!r}: expected key.path=v1,v2,... or key.path=lo:hi:n")
    if ":" in raw:
        if raw.count(":") != 2:
            raise ConfigError(f"--vary {key}={raw}: a range is lo:hi:n (n values from lo to hi)")
        try:
            lo, hi, n = (float(x) for x in raw.split(":"))
        except ValueError:
            raise ConfigError(f"--vary {key}: lo:hi:n must be numbers") from None
        if n < 1 or n != int(n):
            raise ConfigError(f"--vary {key}: n must be a positive integer")
        values = [float(v) for v in np.linspace(lo, hi, int(n))]
        if key_takes_integers(key):
            if bad := [v for v in values if v != round(v)]:
                raise ConfigError(f"--vary {key}={raw}: {bad[0]:g} is not an integer, which {key} "
                                  "must be (choose lo, hi and n with whole steps)")
            values = [int(round(v)) for v in values]
        return key, values
    return key, [load_yaml(v, f"--vary {key}") for v in raw.split(",")]


def member_seed(master: int, index: int) -> int:
    """Seed of member ``index``, from (master seed, index) only."""
    return int(np.random.SeedSequence([master, index]).generate_state(1, np.uint64)[0] >> 1)


def plan(base: Scenario, vary: list[tuple[str, list]], seeds: int) -> list[Member]:
    """The full grid of varied values times ``seeds`` seeds, validated up front."""
    keys = [k for k, _ in vary]
    members = []
    for combo in itertools.product(*(v for _, v in vary)):
        ov = tuple(f"{k}={json.dumps(v)}" for k, v in zip(keys, combo))
        load_scenario(base, list(ov))  # every member must be a valid scenario
        for _ in range(seeds):
            i = len(members)
            members.append(Member(i, ov, member_seed(base.seed, i)))
    return members


def run_member(base: dict, member: Member, out: str, arch: str = "cpu") -> int:
    """Run one member (inside a worker: it starts its own Taichi) and write its CSV."""
    from taichi_chaff.driver.runner import run_whole

    # a stopped member is not done: it raises, and runs again on resuming
    res = run_whole(base, overrides=list(member.overrides) + [f"seed={member.seed}", *ALIGNED],
                    arch=arch, threads=1, keep_snapshots=False, plots=False)
    write_member(out, member.index, {c: res.extents[c] for c in COLUMNS})
    return member.index


def write_member(out: str | Path, index: int, table: dict[str, np.ndarray]) -> None:
    """``members/<index>.csv``: the columns of ``table``, one row per output time."""
    path = Path(out) / "members" / f"{index:05d}.csv"
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(table)
        w.writerows(zip(*table.values()))
    os.replace(tmp, path)  # atomic: a member file is either complete or absent


class MembersFailed(RuntimeError):
    """Some members failed twice (``failed``: index -> reason); the others are written."""

    def __init__(self, out: Path, failed: dict[int, str], total: int, merged: str = "sweep.nc"):
        self.out, self.failed = out, failed
        kept = total - len(failed)
        where = f"; the other {kept} are in {out} (members/, {merged})" if kept else ""
        super().__init__(f"{len(failed)} of {total} members failed twice{where}; "
                         "a rerun retries the failed ones")


def _done(out: Path, members: list[Member]) -> set[int]:
    return {m.index for m in members if (out / "members" / f"{m.index:05d}.csv").exists()}


def sweep(scenario, vary: list[str], seeds: int = 1, out: str | Path = "sweep",
          scheduler: str | None = None, workers: int | None = None, progress: bool = True,
          arch: str = "cpu", overrides: list[str] | None = None, connect_timeout: float = 5.0,
          quiet: bool = False) -> Path:
    """Run the sweep; ``workers=0`` runs serially in this process.

    ``overrides`` (``--set``) apply to ``scenario``, before the varied values. Nothing is
    written before the scheduler answers (within ``connect_timeout`` seconds). A member
    that fails twice is named on stderr; the sweep then writes the others and raises
    ``MembersFailed``. ``quiet`` leaves out the progress bar and the resume line.
    """
    check_counts(1, seeds=seeds)
    check_cluster(workers, connect_timeout)
    base = load_scenario(scenario, overrides)
    members = plan(base, [parse_vary(v) for v in vary], seeds)
    out = check_output_dir(out, resume="manifest.json")  # a stopped sweep resumes in its own
    manifest = {"scenario": base.resolved(), "vary": vary, "seeds": seeds}
    failed = run_members(base, members, out, manifest, scheduler, workers, connect_timeout,
                         progress, quiet, arch)
    merge(out, members)
    if failed:
        raise MembersFailed(out, failed, len(members))
    return out


def check_cluster(workers: int | None, connect_timeout: float) -> None:
    """A ``ConfigError`` unless ``workers`` is None or >= 0 and ``connect_timeout`` > 0."""
    check_counts(0, workers=workers)
    check_positive(connect_timeout=connect_timeout)


def run_members(base: Scenario, members: list[Member], out: Path, manifest: dict,
                scheduler: str | None = None, workers: int | None = None,
                connect_timeout: float = 5.0, progress: bool = True, quiet: bool = False,
                arch: str = "cpu", task=None, label: str = "sweep") -> dict[int, str]:
    """Run the members that ``out`` lacks with ``task`` (default ``run_member``), on
    Dask or serially (``workers=0``); ``manifest`` (with the members added) is written
    first, and must match, every entry, the one of a stopped run there; ``provenance.json``
    last, also when a stop signal ends the run (``interrupted``). Returns the members that
    failed twice: index -> reason."""
    manifest = {**manifest, "members": [{"index": m.index, "overrides": list(m.overrides),
                                         "seed": m.seed} for m in members]}
    mpath = out / "manifest.json"
    fresh = not mpath.exists()  # a new sweep's manifest is made exclusively below
    if not fresh:
        old = json.loads(mpath.read_text())
        if any(old.get(k) != v for k, v in json.loads(json.dumps(manifest)).items()):  # as stored
            raise ConfigError(f"-o {out}: holds a different {label} (members, base scenario or "
                              "options); choose another directory")
    started, t0 = dt.datetime.now(dt.timezone.utc), time.perf_counter()
    try:
        failed = _run_todo(base, members, out, manifest, fresh, scheduler, workers, connect_timeout,
                           progress, quiet, arch, task, label)
    except KeyboardInterrupt:
        _provenance(out, base, members, arch, started, t0, interrupted=True)
        raise
    _provenance(out, base, members, arch, started, t0, interrupted=False)
    return failed


def _provenance(out: Path, base: Scenario, members: list[Member], arch: str, started, t0: float,
                interrupted: bool) -> None:
    """provenance.json of a sweep or prediction, stopped or whole, once its manifest is written."""
    from taichi_chaff.driver.rundir import provenance

    if not (out / "manifest.json").is_file():
        return
    info = provenance(base.seed, arch, 1, started, dt.datetime.now(dt.timezone.utc),
                      time.perf_counter() - t0, 0, interrupted)
    del info["steps"]
    info.update(members=len(members), members_done=len(_done(out, members)))
    (out / "provenance.json").write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")


def _run_todo(base, members, out, manifest, fresh, scheduler, workers, connect_timeout, progress,
              quiet, arch, task, label) -> dict[int, str]:
    """run_members' work: the manifest, then the members not yet done."""
    failed = {}
    mpath = out / "manifest.json"
    with nullcontext() if workers == 0 else _client(scheduler, workers, connect_timeout) as client:
        with open_first(mpath, encoding="utf-8") if fresh else open(mpath, "w", encoding="utf-8") as fh:
            fh.write(json.dumps(manifest, indent=1))
        (out / "members").mkdir(parents=True, exist_ok=True)
        done = _done(out, members)
        todo = [m for m in members if m.index not in done]
        if done and not quiet:
            print(f"{label}: resuming, {len(done)} of {len(members)} members already done",
                  file=sys.stderr)
        args = task or run_member, base.resolved(), todo, str(out), arch
        results = _serial(*args) if client is None else _on_dask(client, *args)
        with Display("members", len(todo), quiet=quiet or not progress) as bar:
            for m, exc in results:
                if isinstance(exc, UserError):  # bad input, found by the first member
                    raise exc
                if exc is not None:
                    failed[m.index] = _reason(exc)
                    what = ", ".join([*m.overrides, f"seed {m.seed}"])
                    print(f"{label}: member {m.index} ({what}) failed twice: {failed[m.index]}",
                          file=sys.stderr)
                bar.advance()
    return failed


def _serial(task, base: dict, todo: list[Member], out: str, arch: str):
    """(member, None or the exception of its second try), one member after the other."""
    for m in todo:
        for _ in range(2):
            try:
                task(base, m, out, arch)
                failure = None
                break
            except Exception as exc:
                failure = exc
        yield m, failure


def _on_dask(client, task, base: dict, todo: list[Member], out: str, arch: str):
    """(member, None or the exception of its last try), as the members finish."""
    from dask.distributed import as_completed

    n = len(todo)
    futures = client.map(task, [base] * n, todo, [out] * n, [arch] * n, pure=False,
                         retries=1)
    member = dict(zip(futures, todo))
    for fut in as_completed(futures):
        try:
            fut.result()
            yield member[fut], None
        except Exception as exc:
            yield member[fut], exc


def _reason(exc: Exception) -> str:
    """Why a member failed, in one line."""
    if type(exc).__name__ == "KilledWorker":  # Dask's word for: its worker process died
        return "its worker process died"
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__


def merge(out: Path, members: list[Member], name: str = "sweep.nc") -> Path:
    """Merged dataset (member x time) of every finished member's columns, as NetCDF."""
    import xarray as xr

    tables = {}
    for m in members:
        p = out / "members" / f"{m.index:05d}.csv"
        if p.exists():
            tables[m.index] = read_columns(p)
    if not tables:
        return out / name
    idx = sorted(tables)
    t = tables[idx[0]]["t"]
    data = {c: (("member", "time"), np.stack([tables[i][c] for i in idx]))
            for c in tables[idx[0]] if c != "t"}
    by_index = {m.index: m for m in members}
    coords = {"member": idx, "time": t, "seed": ("member", [by_index[i].seed for i in idx])}
    for k, ov in enumerate(by_index[idx[0]].overrides):
        key = ov.partition("=")[0]
        coords[key] = ("member", [json.loads(by_index[i].overrides[k].partition("=")[2])
                                  for i in idx])
    ds = xr.Dataset(data, coords=coords)
    path = out / name
    ds.to_netcdf(path, engine="h5netcdf")
    return path


@contextmanager
def _client(scheduler: str | None, workers: int | None, connect_timeout: float):
    """A Dask client of ``scheduler``, or of a new LocalCluster of one single-threaded
    worker process per core (each with its own Taichi); closed with distributed's logs
    silenced, so that a Ctrl-C ends in one line."""
    from dask.distributed import Client
    from distributed.utils import silence_logging_cmgr

    with ExitStack() as stack:  # closes the client, then the cluster, then restores the logs
        stack.enter_context(silence_logging_cmgr(logging.CRITICAL))
        if scheduler:
            try:
                client = Client(scheduler, timeout=connect_timeout)
            except OSError:  # distributed's connect timeout, whatever the cause
                raise UserError(f"--scheduler {scheduler}: no Dask scheduler answered within "
                                f"{connect_timeout:g} s (--connect-timeout)") from None
            except Exception as exc:  # a bad address, or something else listening there
                raise UserError(f"--scheduler {scheduler}: cannot connect ({_reason(exc)})") from None
        else:
            client = Client(stack.enter_context(_local_cluster(workers)))
        stack.enter_context(client)
        yield client


@contextmanager
def _local_cluster(workers: int | None):
    """A LocalCluster whose workers ignore Ctrl-C: they are forked from a forkserver that
    ignores it. A Ctrl-C while the cluster starts takes effect once it can be closed."""
    import dask
    from dask.distributed import LocalCluster

    with ExitStack() as stack:
        stack.enter_context(dask.config.set(LOCAL_SCHEDULER))
        with _sigint_deferred():
            if _main_thread() and "forkserver" in multiprocessing.get_all_start_methods():  # POSIX
                stack.enter_context(dask.config.set(FORKSERVER))  # for restarted workers too
                _start_forkserver()
            cluster = stack.enter_context(LocalCluster(
                n_workers=workers or os.cpu_count(), threads_per_worker=1, processes=True,
                dashboard_address=":0", silence_logs=logging.CRITICAL))
        yield cluster


def _main_thread() -> bool:
    """Whether this is the main thread, the one where signal handlers are set and run."""
    return threading.current_thread() is threading.main_thread()


@contextmanager
def _sigint_deferred():
    """A Ctrl-C meanwhile raises KeyboardInterrupt at the end of the block (where a Ctrl-C
    raises it at all: in the main thread, with Python's handler in place)."""
    if not _main_thread() or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield
        return
    caught = []
    signal.signal(signal.SIGINT, lambda *_: caught.append(True))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if caught:
        raise KeyboardInterrupt


def _start_forkserver() -> None:
    """Start the forkserver of the worker processes with SIGINT ignored: the workers forked
    from it inherit that from birth, so a Ctrl-C stops only this process, which closes them."""
    from multiprocessing import forkserver

    from distributed.utils import get_mp_context

    get_mp_context()  # distributed's modules to preload in the forkserver, before it starts
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, previous)
