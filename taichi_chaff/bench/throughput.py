"""``taichi-chaff bench``: chaff-steps per second of the Taichi step and of the NumPy oracle;
with ``--run``, whole simulations of the sled and the machine's limits (docs/performance.md)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from taichi_chaff import runtime
from taichi_chaff.bench.grid import GRID_SIZES, bench_grid, best_of, random_points
from taichi_chaff.driver.resources import run_memory_bytes
from taichi_chaff.driver.schedule import schedule
from taichi_chaff.errors import ConfigError
from taichi_chaff.physics.launcher import initial_cloud
from taichi_chaff.physics.reference import ReferenceStep
from taichi_chaff.physics.solver import Simulation
from taichi_chaff.scenario.load import load_scenario

STEP_SIZES = (1_000, 10_000, 100_000, 1_000_000)  # the step benchmark's N
RUN_SIZES = (1_000, 10_000, 100_000)  # the run benchmark's N
# N of the memory measurement, whatever the run's sizes: below about 1e5 chaffs the
# growth hides under the process's peak while it compiles (docs/performance.md).
MEMORY_SIZES = (1_000, 1_000_000)


def _rate(fn, n: int, steps: int) -> float:
    """Chaff-steps per second, best of three runs of ``steps`` steps (warmed up by
    the caller)."""
    return n * steps / best_of(lambda: fn(steps), repeats=3, budget_s=0.0, warm_up=False)


def step_rates(n: int, steps: int, numpy_max: int, arch: str, threads: int | None) -> dict:
    """Step rates of N = ``n`` chaffs without and with interference (chaffs spread
    uniformly with about 20 neighbours each within the cutoff) and, up to ``numpy_max``,
    the NumPy reference's rate (without interference)."""
    import taichi as ti

    base = [f"chaff.count={n}", "ground.enabled=false", "time.rtol=null"]  # fixed steps
    row = {"n": n}
    # With interference: the shipped refresh every 8 steps, without the every-step
    # refresh of the first 50 ms (the points are spread, not a stack).
    for key, extra in (("taichi", "false"), ("taichi_interference", "true")):
        sc = load_scenario(None, base + [f"interference.enabled={extra}",
                                         "interference.every_step_until_s=0"])
        state = initial_cloud(sc)
        state.pos = random_points(n)  # about 20 neighbours within the cutoff
        sim = Simulation(sc, arch=arch, threads=threads, state=state)
        sim.advance(2)  # compile and warm up
        ti.sync()

        def taichi_steps(k, sim=sim):
            sim.advance(k)
            ti.sync()

        row[f"{key}_chaff_steps_per_s"] = _rate(taichi_steps, n, steps)
    if n <= numpy_max:
        sc = load_scenario(None, base + ["interference.enabled=false"])
        ref, st = ReferenceStep(sc), [initial_cloud(sc)]

        def numpy_steps(k):
            for _ in range(k):
                st[0] = ref.step(st[0])

        k = max(1, min(steps, 2_000_000 // n))
        row["numpy_chaff_steps_per_s"] = _rate(numpy_steps, n, k)
        row["speedup"] = row["taichi_chaff_steps_per_s"] / row["numpy_chaff_steps_per_s"]
    return row


def bench(sizes: list[int] | None = None, steps: int = 20, numpy_max: int = 100_000,
          arch: str = "cpu", threads: int | None = None) -> dict:
    """The step rates at each N of ``sizes`` (default STEP_SIZES) and the neighbour-search
    benchmark at the same N (default GRID_SIZES), printed as JSON."""
    sc = load_scenario(None)
    rows = [step_rates(n, steps, numpy_max, arch, threads) for n in sizes or STEP_SIZES]
    report = {"arch": runtime.init(arch, sc.numerics.precision, threads).arch,
              "threads": threads or os.cpu_count(), "substeps": sc.rotation.substeps,
              "precision": sc.numerics.precision, "dt_s": sc.time.dt_s, "steps": rows,
              "grid": bench_grid(sizes or GRID_SIZES)}
    print(json.dumps(report, indent=2))
    return report


def machine_limits(seconds: float = 0.5) -> dict:
    """The roofline's ceilings on this machine (docs/performance.md, "Roofline"): memory
    bandwidth of a Taichi triad a = b + s c over 3 x 64 MiB (24 bytes per element, as
    STREAM counts it) and the peak f64 rate, as the BLAS matrix product under NumPy reaches
    it (SIMD on every core). Best of repeated calls, about ``seconds`` each."""
    import taichi as ti

    n = 1 << 23
    a, b, c = (ti.field(ti.f64, shape=n) for _ in range(3))

    @ti.kernel
    def triad():
        for i in a:
            a[i] = b[i] + 0.5 * c[i]

    def synced():
        triad()
        ti.sync()

    mat = np.random.default_rng(0).standard_normal((1024, 1024))
    return {"bandwidth_GB_s": 24 * n / best_of(synced, repeats=3, budget_s=seconds) / 1e9,
            "peak_f64_GFLOP_s": 2 * 1024**3 / best_of(lambda: mat @ mat, repeats=3, budget_s=seconds) / 1e9}


def run_rates(n: int, duration_s: float, arch: str, threads: int | None) -> dict:
    """The sled scenario with ``n`` chaffs for ``duration_s``, stepped as ``run`` steps it (to
    every output and frame time, the state fetched there) without the outputs' own work:
    wall time and accepted steps of the dense phase (interference refreshed every step)
    and of the rest, chaff-steps per second, the wall time projected to the scenario's
    2 s, and the wall time since the start at each output time (``timeline``)."""
    import taichi as ti

    sc = load_scenario(None, [f"chaff.count={n}", f"time.duration_s={duration_s}"])
    outputs = schedule(sc).outputs
    visits = sorted(outputs | set(schedule(sc).frames))
    t0 = time.perf_counter()
    sim = Simulation(sc, arch=arch, threads=threads)
    sim.advance(1)  # compiles, or loads the kernel cache
    ti.sync()
    row = {"n": n, "setup_s": time.perf_counter() - t0, "timeline": []}
    start = time.perf_counter()
    for phase, last in (("dense", sim.dense_steps), ("sparse", visits[-1])):
        steps0, t0 = sim.step_counts(), time.perf_counter()
        for step in [s for s in visits if sim.steps < s < last] + [last]:
            sim.advance(step - sim.steps)
            sim.state()
            if step in outputs:
                row["timeline"].append([sim.time, time.perf_counter() - start])
        ti.sync()
        wall = time.perf_counter() - t0
        accepted, rejected = np.subtract(sim.step_counts(), steps0)
        row[phase] = {"until_s": sim.time, "wall_s": wall, "steps_per_chaff": accepted / n,
                      "rejected_per_chaff": rejected / n,
                      "chaff_steps_per_s": accepted / wall if wall > 0 else None}
    sim.close()
    sparse_s = row["sparse"]["until_s"] - row["dense"]["until_s"]
    row["projected_2s_wall_s"] = row["dense"]["wall_s"] + row["sparse"]["wall_s"] * (
        2.0 - row["dense"]["until_s"]) / sparse_s
    return row


def peak_memory_bytes() -> int:
    """This process's peak resident memory since its exec: VmHWM of /proc/self/status.
    getrusage's ru_maxrss would not do: Linux carries the parent's mark over the fork and
    exec, so a probe started from a large process reported that process's size
    (docs/performance.md, "Large N"). Without procfs, ru_maxrss all the same."""
    try:
        with open("/proc/self/status") as f:
            return next(int(v.split()[1]) * 1024 for v in f if v.startswith("VmHWM:"))
    except OSError:
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * (1 if sys.platform == "darwin" else 1024)


_PEAK_MEMORY = """
import sys
from taichi_chaff.bench.throughput import peak_memory_bytes
from taichi_chaff.physics.solver import Simulation
from taichi_chaff.scenario.load import load_scenario
sim = Simulation(load_scenario(None, [f"chaff.count={sys.argv[1]}"]), arch=sys.argv[2])
sim.advance(1)
sim.state()
print(peak_memory_bytes())
"""


def memory_per_chaff(sizes: list[int], arch: str) -> dict:
    """Bytes per chaff of a simulation, measured: the peak resident memory of a fresh
    process that builds the sled at each N, steps it once and fetches its state, as
    the growth from the smallest to the largest N (which leaves out what does not
    scale: Python, Taichi, compiled kernels); against ``driver.resources``' estimate
    of the same (device fields, grid, host copies, without kept snapshots). Each N runs
    twice in a row, with a kernel cache of its own, and the second counts: a process
    that compiles peaks with the compiler, and Taichi writes its offline kernel cache
    when a process ends, so the first fills it (a cache past Taichi's size limit evicts
    kernels at each exit: docs/performance.md, "Large N")."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": cache}

        def peak_rss(n: int) -> int:
            return int(subprocess.run([sys.executable, "-c", _PEAK_MEMORY, str(n), arch], check=True,
                                      capture_output=True, text=True, env=env).stdout.split()[-1])

        peak = {}
        for n in (min(sizes), max(sizes)):
            peak_rss(n)  # fills the kernel cache with this N's kernels
            peak[n] = peak_rss(n)  # at once, before the other N's can evict them
    lo, hi = sorted(peak)
    estimate = [run_memory_bytes(load_scenario(None, [f"chaff.count={n}"]), False, 0) for n in (lo, hi)]
    return {"peak_rss_bytes": peak, "measured": (peak[hi] - peak[lo]) / (hi - lo),
            "resources_estimate": (estimate[1] - estimate[0]) / (hi - lo)}


def bench_run(sizes: list[int] | None = None, duration_s: float = 0.2, arch: str = "cpu",
              threads: int | None = None) -> dict:
    """``taichi-chaff bench --run``: ``run_rates`` at each N of ``sizes`` (default RUN_SIZES),
    the machine's limits and the memory per chaff (at MEMORY_SIZES), printed as JSON."""
    sc = load_scenario(None)
    every = sc.time.output_interval_s
    if not (sc.interference.every_step_until_s < duration_s <= sc.time.duration_s
            and abs(duration_s / every - round(duration_s / every)) < 1e-9):
        raise ConfigError(f"--duration {duration_s:g}: must be a multiple of the output interval "
                          f"({every:g} s) beyond the dense phase "
                          f"({sc.interference.every_step_until_s:g} s), within the scenario's "
                          f"{sc.time.duration_s:g} s")
    report = {"arch": runtime.init(arch, sc.numerics.precision, threads).arch,
              "threads": threads or os.cpu_count(), "rtol": sc.time.rtol, "dt_s": sc.time.dt_s,
              "machine": machine_limits(),
              "runs": [run_rates(n, duration_s, arch, threads) for n in sorted(sizes or RUN_SIZES)]}
    report["bytes_per_chaff"] = memory_per_chaff(list(MEMORY_SIZES), arch)
    print(json.dumps(report, indent=2))
    return report
