"""What the reproducibility tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

import json
import subprocess
import sys

import numpy as np

CHILD = r"""
import json, sys
import numpy as np
import taichi as ti
from taichi_chaff.driver.runner import run

threads, out, overrides = int(sys.argv[1]), sys.argv[2], json.loads(sys.argv[3])
res = run(None, threads=threads, overrides=overrides, plots=False)
arrays = {f"{name}_{k}": getattr(st, name) for k, st in enumerate(res.snapshots)
          for name in ("pos", "vel", "quat", "omega", "grounded")}
arrays.update({f"ext_{c}": v for c, v in res.extents.items()})
np.savez(out, **arrays)
print(json.dumps({"threads": ti.lang.impl.current_cfg().cpu_max_num_threads}))
"""


def run_at_threads(tmp_path, overrides, thread_counts=(1, 2), timeout=300):
    procs = {}
    for k in thread_counts:
        procs[k] = subprocess.Popen(
            [sys.executable, "-c", CHILD, str(k), str(tmp_path / f"t{k}.npz"),
             json.dumps(overrides)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    results = {}
    for k, p in procs.items():
        out, err = p.communicate(timeout=timeout)
        assert p.returncode == 0, err[-2000:]
        assert json.loads(out.strip().splitlines()[-1])["threads"] == k  # really k threads
        with np.load(tmp_path / f"t{k}.npz") as z:
            results[k] = {name: z[name] for name in z.files}
    return results


def assert_identical(results):
    (k0, ref), *others = results.items()
    for k, got in others:
        assert got.keys() == ref.keys()
        for name in ref:
            assert np.array_equal(got[name], ref[name]), f"{name}: {k0} vs {k} threads"


COMMON = ["seed=7", "chaff.count=300", "time.duration_s=0.1", "launcher.omega_dispersion_rad_s=200"]
