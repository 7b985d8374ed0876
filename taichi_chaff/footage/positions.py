"""Extents of a simulated cloud as footage measures them (docs/compare.md, "Extents from
positions").

The foils a camera detects, those in its frame whose peak pixel reaches the segmentation's
detection level (``render.renderer.Radiometry.intensity``), are projected through its
pinhole and measured in metres at the track's range along the footage's axes: the
envelope (max - min) and the 1-99 % span of their signal. The round-trip test and
``compare --run`` use this one definition.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from taichi_chaff.footage.readers import CameraSpec
from taichi_chaff.render.camera_file import image_points

if TYPE_CHECKING:
    from taichi_chaff.render.renderer import Radiometry


def weighted_span(s: np.ndarray, w: np.ndarray, lo: float = 0.01, hi: float = 0.99) -> float:
    """Distance between the lo and hi quantiles of values s with weights w (midpoint rule
    on the sorted cumulative weights)."""
    order = np.argsort(s)
    s, w = s[order], w[order]
    c = np.cumsum(w)
    if not len(s) or c[-1] <= 0:
        return 0.0
    a, b = np.interp([lo * c[-1], hi * c[-1]], c - 0.5 * w, s)
    return float(b - a)


def position_extents(rad: Radiometry, index: int, spec: CameraSpec, pos: np.ndarray,
                     triad: np.ndarray, t: float, level: float,
                     region: np.ndarray | None = None) -> dict[str, float]:
    """Of the foils camera ``index`` detects at time t (in view, peak pixel at least
    ``level`` counts, inside ``region`` where given): the envelope ``x_len``, ``y_len``
    (max - min), the 1-99 % span ``x_span_1_99``, ``y_span_1_99`` of their signal (each foil weighted
    by its power at the aperture, I / R^2, as the footage's pixels weigh it), in metres
    along the footage's axes, and ``foils``, their number."""
    fi = rad.intensity(index, pos, triad, t)
    cam = rad.cams[index].cam
    keep = fi.in_view & (fi.peak_counts >= level)
    uv = image_points(rad.cams[index], pos)
    if region is not None:
        iu, iv = np.clip(uv.astype(np.int64), 0, [cam.resolution[0] - 1, cam.resolution[1] - 1]).T
        keep &= region[iv, iu]
    power = fi.intensity_w_sr[keep] / np.sum((pos[keep] - cam.position_m) ** 2, axis=1)
    pts = uv[keep] - spec.origin(region.shape if region is not None else cam.resolution[::-1])
    out = dict(foils=float(np.count_nonzero(keep)))
    for name, axis in zip("xy", spec.axes()):
        s = pts @ axis * spec.metres_per_px
        out[f"{name}_len"] = float(np.ptp(s)) if len(s) else 0.0
        out[f"{name}_span_1_99"] = weighted_span(s, power)
    return out


def run_extents(run_dir: str | Path, index: int, spec: CameraSpec, times: np.ndarray,
                levels: np.ndarray) -> list[dict[str, float]]:
    """``position_extents`` of the run directory's camera ``index`` at each of ``times``
    (the nearest snapshot), with the detection levels ``levels`` (counts)."""
    import h5py

    from taichi_chaff.render.renderer import Radiometry
    from taichi_chaff.scenario.load import load_scenario

    rad = Radiometry(load_scenario(Path(run_dir) / "config.yaml"), [index])
    with h5py.File(Path(run_dir) / "snapshots.h5", "r") as f:
        t_snap = f["t"][:]
        rows = [int(np.argmin(np.abs(t_snap - t))) for t in times]
        return [position_extents(rad, index, spec, f["pos"][k], f["triad"][k], float(t_snap[k]), level)
                for k, level in zip(rows, levels)]
