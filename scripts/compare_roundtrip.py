"""The figure of docs/compare.md's round trip (``taichi_chaff.footage.roundtrip``): each
imager's frames of a run of the shipped sled scenario measured by ``compare`` at its
defaults, against the positions of the foils each imager detects.

    taichi-chaff run -o runs/sled && python scripts/compare_roundtrip.py runs/sled

Writes renders/compare_roundtrip.png and prints, per imager, the median relative errors
from 0.1 s on.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import cv2
import matplotlib
import numpy as np

from taichi_chaff.footage.compare import stretch
from taichi_chaff.footage.readers import read_footage
from taichi_chaff.footage.roundtrip import MEASURES, RoundTrip, round_trip
from taichi_chaff.footage.segment import Segmenter

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

SHOW_S = 0.5  # the frame shown
FROM_S = 0.1  # medians from this time on


def shown_cut(run_dir: Path, trip: RoundTrip):
    """The segmentation of the frame at SHOW_S, the frames before the launch as background."""
    frames = read_footage(run_dir / "frames" / trip.camera)
    seg = Segmenter(frames[:trip.launch], np.ones(frames.shape[1:], bool), trip.spec.segment)
    j = trip.launch + int(round(SHOW_S * trip.spec.frame_rate_hz))
    return seg.segment(frames[j], j)


def frame_panel(ax, cut, trip: RoundTrip) -> None:
    """The shown frame around the cloud: residual, cloud pixels, detections, mask outline."""
    rows, cols = np.nonzero(cut.mask | cut.pixels)
    pad = 15
    y0, y1 = max(rows.min() - pad, 0), min(rows.max() + pad + 1, cut.resid.shape[0])
    x0, x1 = max(cols.min() - pad, 0), min(cols.max() + pad + 1, cut.resid.shape[1])
    img = cv2.cvtColor(stretch(cut.resid[y0:y1, x0:x1]), cv2.COLOR_GRAY2RGB)
    contours, _ = cv2.findContours(cut.mask[y0:y1, x0:x1].astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    cv2.drawContours(img, contours, -1, (0, 255, 255), 1)
    m = trip.spec.metres_per_px
    extent = (x0 * m, x1 * m, y1 * m, y0 * m)
    ax.imshow(img, extent=extent, interpolation="nearest")
    ys, xs = np.nonzero(cut.pixels[y0:y1, x0:x1])
    ax.scatter((xs + x0 + 0.5) * m, (ys + y0 + 0.5) * m, s=1.0, c="orange", lw=0, label="cloud pixels")
    ax.scatter(cut.peaks[:, 0] * m, cut.peaks[:, 1] * m, s=6, facecolors="none", edgecolors="red",
               lw=0.5, label=f"{len(cut.peaks)} detections")
    ax.plot([], [], color="cyan", label="mask")
    ax.set(title=f"{trip.camera}: t = {SHOW_S:g} s, {m:.2g} m/px", xlabel="image x (m at the launch range)",
           ylabel="image y (m, down)")
    ax.legend(loc="lower right", fontsize=7, markerscale=3)


def curve_panel(ax, trip: RoundTrip, measure: str, title: str) -> None:
    t = trip.times
    for name, colour in (("x", "C0"), ("y", "C1")):
        key = f"{name}_{measure}"
        ax.plot(t, [r[key] for r in trip.rows], color=colour, label=f"{name.upper()} compare")
        ax.plot(t, [p[key] for p in trip.truth], color="k", ls=":", lw=1.2,
                label="positions" if name == "x" else None)
    ax.set(title=title, xlabel="time since launch (s)", ylabel="m")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path, help="a run directory of the shipped sled scenario")
    ap.add_argument("-o", "--out", type=Path, default=Path("renders/compare_roundtrip.png"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        trips = round_trip(args.run_dir, tmp)
    fig, axes = plt.subplots(len(trips), 3, figsize=(15, 4.6 * len(trips)),
                             gridspec_kw=dict(width_ratios=[1.3, 1, 1]), squeeze=False)
    for row, trip in zip(axes, trips.values()):
        frame_panel(row[0], shown_cut(args.run_dir, trip), trip)
        curve_panel(row[1], trip, "len", f"{trip.camera}: envelope (max - min)")
        curve_panel(row[2], trip, "span_1_99", f"{trip.camera}: 1-99 % span of the signal")
        err = trip.errors(FROM_S)
        print(f"{trip.camera}: median error from {FROM_S:g} s ({', '.join(MEASURES)}): "
              f"{np.round(100 * np.median(err, axis=0), 2)} % signed, "
              f"{np.round(100 * np.median(np.abs(err), axis=0), 2)} % absolute")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
