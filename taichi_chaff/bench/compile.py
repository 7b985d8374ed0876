"""``taichi-chaff bench --compile``: the wait for compiled kernels, each series of runs
from an empty kernel cache (docs/performance.md, "Compilation").

Every run is a fresh process (``python -m taichi_chaff.bench.compile OUT -- ARGS``:
``taichi-chaff -q run ARGS`` with each kernel launch watched) with Taichi's offline cache
in a new temporary directory (``TI_OFFLINE_CACHE_FILE_PATH``), shared by the runs of one
series: its wall time, the kernel variants it built (a kernel's first launch with a new
set of compile-time arguments: compiled, or loaded from the cache), the seconds of each
such first launch, and the files it added to the cache (the variants compiled anew).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

SHORT = ["--set", "time.duration_s=0.2", "--set", "cameras=[]"]
COUNT_1200, COUNT_1E4 = ["--set", "chaff.count=1200"], ["--set", "chaff.count=10000"]
PHYSICAL = ["--set", "aero.preset=physical"]
ALONE = ["--set", "interference.enabled=false"]
# Series of runs, each series on an empty cache: (name, run arguments)
PLAN = {
    "default": [("default_cold", []), ("default_warm", [])],
    "short": [("short_1000", SHORT), ("count_1200_new", SHORT + COUNT_1200),
              ("count_1200_warm", SHORT + COUNT_1200), ("count_1e4_new", SHORT + COUNT_1E4),
              ("count_1e4_warm", SHORT + COUNT_1E4), ("physical_new", SHORT + PHYSICAL),
              ("physical_warm", SHORT + PHYSICAL), ("alone_new", SHORT + ALONE),
              ("alone_warm", SHORT + ALONE)],
}
RATIOS = {"default": ("default_cold", "default_warm"), "count_1200": ("count_1200_new", "count_1200_warm"),
          "count_1e4": ("count_1e4_new", "count_1e4_warm"), "physical": ("physical_new", "physical_warm"),
          "alone": ("alone_new", "alone_warm")}
NOTE = ("default_*: the default run (2 s, with its cameras); every other run 0.2 s without cameras "
        "(--set time.duration_s=0.2 --set cameras=[]; alone_*: without interference), after the runs "
        "above it in its series, on the same cache. variants: kernel variants built (compiled, or "
        "loaded from the cache); cache_files_added: those compiled anew; first_launch_s: seconds of "
        "each variant's first launch (its compilation or loading, and one launch's work), by kernel.")


def timed_run(cache: Path, args: list[str], arch: str, threads: int | None) -> dict:
    """One watched run on the kernel cache ``cache``."""
    before = set(os.listdir(cache))
    extra = ["--arch", arch] + (["--threads", str(threads)] if threads else [])
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "taichi_chaff.bench.compile", f"{out}/launches.json",
                        "--", "-o", f"{out}/run", *args, *extra], check=True,
                       env={**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": str(cache)})
        wall = time.perf_counter() - t0
        first = json.loads(Path(out, "launches.json").read_text())
    added = [f for f in set(os.listdir(cache)) - before if f.endswith(".tic")]
    return {"args": args, "wall_s": round(wall, 2), "variants": sum(map(len, first.values())),
            "cache_files_added": len(added), "first_launch_s": first}


def bench_compile(arch: str = "cpu", threads: int | None = None, plan: dict = PLAN) -> dict:
    """The runs of ``plan``, each series on an empty cache, and the cold over warm wall
    times (``RATIOS``, where the plan has both runs), printed as JSON."""
    runs = {}
    for series in plan.values():
        with tempfile.TemporaryDirectory() as cache:
            for name, args in series:
                runs[name] = timed_run(Path(cache), args, arch, threads)
    report = {"note": NOTE, "runs": runs,
              "cold_over_warm": {k: round(runs[a]["wall_s"] / runs[b]["wall_s"], 2)
                                 for k, (a, b) in RATIOS.items() if a in runs and b in runs}}
    print(json.dumps(report, indent=2))
    return report


def watched_run(out: str, args: list[str]) -> None:
    """``taichi-chaff -q run ARGS`` (``python -m taichi_chaff``, which exits), timing the
    first launch of each kernel variant; their seconds, by kernel name, go to ``out`` as
    JSON."""
    import runpy

    from taichi.lang.kernel_impl import Kernel

    first = defaultdict(list)
    call = Kernel.__call__

    def watched(self, *a, **kw):
        n, t0 = len(self.compiled_kernels), time.perf_counter()
        ret = call(self, *a, **kw)
        if len(self.compiled_kernels) > n:
            first[self.func.__name__].append(round(time.perf_counter() - t0, 3))
        return ret

    Kernel.__call__ = watched
    sys.argv = ["taichi-chaff", "-q", "run", *args]
    try:
        runpy.run_module("taichi_chaff", run_name="__main__")
    finally:
        Path(out).write_text(json.dumps(first, indent=1))


if __name__ == "__main__":
    watched_run(sys.argv[1], sys.argv[sys.argv.index("--") + 1:])
