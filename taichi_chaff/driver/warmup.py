"""``taichi-chaff warmup``: the default run's kernels compiled into Taichi's offline cache.

A run of the embedded default scenario, shortened and with few chaffs, into a temporary
directory: the chaffs' capacity class (kernels.dynamics.capacity) and the cameras are the
default run's, so it launches, and compiles where the cache lacks them, the same step,
interference and renderer kernels. Every scenario of that class then starts from the
cache: the terms are read at run time (physics/terms.py), and only a fixed-step scenario
(``time.rtol: null``) or packets compile a step of their own (docs/performance.md,
"Compilation").
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from taichi_chaff.driver.runner import run

# Short enough to be quick, long enough for a refresh, a step and a camera frame
OVERRIDES = ["chaff.count=16", "time.duration_s=0.01", "time.output_interval_s=0.01"]


def warmup(arch: str = "cpu", threads: int | None = None) -> float:
    """Launch the default run's kernels once; returns the seconds it took."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as out:
        run(None, out_dir=Path(out) / "run", arch=arch, threads=threads, overrides=OVERRIDES,
            plots=False)
    return time.perf_counter() - t0
