"""``taichi-chaff bench --render``: frames per second of the thermal-imager renderer.

One 640 x 512 camera (the default, 500 m from the launch point) looks at a synthetic
cloud of N chaffs, with and without PSF and detector noise; the time per frame runs
from the host chaff state to the uint16 counts on the host. The cost of writing the
files of one frame (16-bit PNG alone, and with the preview and the two videos) is
timed separately.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from taichi_chaff.render.frames import PNG_FLAGS, CameraFiles
from taichi_chaff.render.renderer import Renderer
from taichi_chaff.scenario.load import load_scenario

CLOUD_RADIUS_M = 20.0
RENDER_SIZES = (1_000, 100_000, 1_000_000)  # the renderer benchmark's N


def synthetic_cloud(n: int, centre=(0.0, 21.5, 0.0), seed: int = 0):
    """Positions uniform in a ball of CLOUD_RADIUS_M and uniformly random attitudes."""
    rng = np.random.default_rng(seed)
    d = rng.standard_normal((n, 3))
    d *= (CLOUD_RADIUS_M * rng.random(n) ** (1 / 3) / np.linalg.norm(d, axis=1))[:, None]
    return np.asarray(centre) + d, Rotation.random(n, random_state=seed).as_matrix()


def _per_frame_s(fn, budget_s: float = 2.0, most: int = 50) -> float:
    fn(0)  # compile and warm up
    t0, k = time.perf_counter(), 0
    while k < most and (k < 3 or time.perf_counter() - t0 < budget_s):
        k += 1
        fn(k)
    return (time.perf_counter() - t0) / k


def bench_render(sizes: list[int] | None = None, arch: str = "cpu", threads: int | None = None) -> dict:
    """Frames per second at each N of ``sizes`` (default RENDER_SIZES), printed as JSON."""
    results, frame, sc = [], None, None
    for n in sizes or RENDER_SIZES:
        pos, triad = synthetic_cloud(n)
        for full in (False, True):
            cam = "{name: bench}" if full else "{name: bench, psf: none, detector: {netd_k: 0}}"
            sc = load_scenario(None, [f"chaff.count={n}", f"cameras=[{cam}]"])
            r = Renderer(sc, arch, threads)

            def render(k):
                nonlocal frame
                frame = r.frames(pos, triad, 0.5 + 0.01 * k)[0]

            s = _per_frame_s(render)
            results.append({"n": n, "psf_and_noise": full, "ms_per_frame": round(1e3 * s, 3),
                            "frames_per_s": round(1.0 / s, 1)})
    with tempfile.TemporaryDirectory() as tmp:
        CameraFiles.prepare(Path(tmp), sc.cameras[0])
        files = CameraFiles(Path(tmp), sc.cameras[0], int(frame.min()))
        png = _per_frame_s(lambda k: cv2.imwrite(os.path.join(tmp, f"{k}.png"), frame, PNG_FLAGS))
        every = _per_frame_s(lambda k: files.write(k, 0.01 * k, frame))
        files.close()
    report = {"arch": r.arch, "threads": threads or os.cpu_count(),
              "resolution": list(sc.cameras[0].resolution), "results": results,
              "write_ms_per_frame": {"png16": round(1e3 * png, 3),
                                     "png16_preview_mp4_ffv1": round(1e3 * every, 3)}}
    print(json.dumps(report, indent=2))
    return report
