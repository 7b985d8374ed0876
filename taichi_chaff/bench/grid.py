"""Neighbour-search benchmark: grid build plus one neighbour pass, against brute
force and, when ``warp-lang`` is installed, against ``warp.HashGrid`` on the same points."""

from __future__ import annotations

import contextlib
import json
import math
import sys
import time

import numpy as np
import taichi as ti

from taichi_chaff import runtime

CUTOFF = 10.0 * math.sqrt(0.025 * 0.030 / math.pi)  # 10 R of the default chaff
NEIGHBOURS = 20  # mean neighbours within the cutoff


def random_points(n: int, seed: int = 0) -> np.ndarray:
    """Uniform points in a cube holding about NEIGHBOURS others within CUTOFF."""
    side = (n * 4.0 / 3.0 * math.pi * CUTOFF**3 / NEIGHBOURS) ** (1.0 / 3.0)
    return np.random.default_rng(seed).uniform(0.0, side, (n, 3))


GRID_SIZES = (10_000, 100_000, 1_000_000)  # the neighbour-search benchmark's N


def best_of(fn, repeats: int = 5, budget_s: float = 0.5, warm_up: bool = True) -> float:
    """Fastest of at least ``repeats`` calls, after a warm-up call (compilation), more
    for short calls (up to ``budget_s`` in all): a 2 ms call needs many tries to show
    its speed on a shared machine."""
    if warm_up:
        fn()
    times = []
    while len(times) < repeats or (sum(times) < budget_s and len(times) < 200):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def time_taichi(pts: np.ndarray, brute: bool) -> dict:
    """Grid build plus neighbour pass with f64 positions (the simulation's precision)
    and f32 ones (warp's); the brute force in f64."""
    from taichi_chaff.kernels.grid import HashGrid
    from taichi_chaff.physics.interference import default_table_size

    n = len(pts)
    cnt, ids = ti.field(ti.i32, shape=n), ti.field(ti.i64, shape=n)
    out, fields = {}, {}
    for key, dtype in (("grid_f32_s", ti.f32), ("grid_s", ti.f64)):
        pos = fields[key] = ti.Vector.field(3, dtype, shape=n)
        pos.from_numpy(pts.astype(np.float64 if dtype == ti.f64 else np.float32))
        grid = HashGrid(n, default_table_size(n), dtype)

        def grid_pass():
            grid.build(pos, CUTOFF)
            grid.count_neighbours(1.0 / CUTOFF, CUTOFF, cnt, ids)
            ti.sync()

        out[key] = best_of(grid_pass)
    grid_counts = cnt.to_numpy()  # of the f64 pass, the last one
    out["mean_neighbours"] = float(grid_counts.mean())
    if brute:
        pos = fields["grid_s"]

        @ti.kernel
        def brute_pass():
            for i in pos:
                c = 0
                for k in range(n):
                    if k != i and (pos[k] - pos[i]).norm() < CUTOFF:
                        c += 1
                cnt[i] = c

        def run_brute():
            brute_pass()
            ti.sync()

        out["brute_s"] = best_of(run_brute, repeats=3)
        out["counts_match_brute"] = bool(np.array_equal(cnt.to_numpy(), grid_counts))
    return out


def time_warp(pts: np.ndarray) -> float | None:
    """warp's build plus pass, or None without warp. Warp prints its banner and
    module loads on stdout, which carries the bench's JSON: they go to stderr."""
    with contextlib.redirect_stdout(sys.stderr):
        return _time_warp(pts)


def _time_warp(pts: np.ndarray) -> float | None:
    try:
        import warp as wp
    except ImportError:
        return None
    wp.config.quiet = True
    wp.init()

    @wp.kernel
    def count(grid: wp.uint64, points: wp.array(dtype=wp.vec3), radius: float,
              counts: wp.array(dtype=int)):
        tid = wp.tid()
        i = wp.hash_grid_point_id(grid, tid)
        p = points[i]
        query = wp.hash_grid_query(grid, p, radius)
        index = int(0)
        c = int(0)
        while wp.hash_grid_query_next(query, index):
            if index != i and wp.length(points[index] - p) < radius:
                c += 1
        counts[i] = c

    points = wp.array(pts.astype(np.float32), dtype=wp.vec3, device="cpu")
    counts = wp.zeros(len(pts), dtype=int, device="cpu")
    grid = wp.HashGrid(128, 128, 128, device="cpu")

    def warp_pass():
        grid.build(points, CUTOFF)
        wp.launch(count, dim=len(pts), inputs=[grid.id, points, CUTOFF, counts], device="cpu")
        wp.synchronize()

    return best_of(warp_pass)


def bench_grid(sizes=GRID_SIZES, brute_max: int = 10_000) -> list[dict]:
    rows = []
    for n in sizes:
        pts = random_points(n)
        row = {"n": n, **time_taichi(pts, brute=n <= brute_max)}
        if "brute_s" in row:
            row["speedup_vs_brute"] = row["brute_s"] / row["grid_s"]
        warp_s = time_warp(pts)
        if warp_s is not None:
            row["warp_s"] = warp_s
            row["ratio_to_warp"] = row["grid_f32_s"] / warp_s  # both f32
            row["ratio_to_warp_f64"] = row["grid_s"] / warp_s
        rows.append(row)
    return rows


def print_grid_bench(sizes=None, arch: str = "cpu", threads: int | None = None) -> list[dict]:
    """``taichi-chaff bench --grid``: the neighbour-search rows alone at each N of
    ``sizes`` (default GRID_SIZES), as JSON."""
    got = runtime.init(arch, "f64", threads).arch
    rows = bench_grid(sizes or GRID_SIZES)
    print(json.dumps({"arch": got, "cutoff_m": CUTOFF, "grid": rows}, indent=2))
    return rows
