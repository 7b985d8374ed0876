"""``frames/<camera>/camera.yaml``: a camera as ``taichi-chaff compare --camera`` reads
footage's camera (docs/compare.md, "Camera description"), written with its frames.

The description is the pinhole's: the range is the launch point's depth along the view
axis (metres at the track), the track direction is the carrier's direction projected
into the image, the launch pixel is the launch point's projection and the launch frame
the index of the frame at t = 0; gain and offset are the detector's.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from taichi_chaff.errors import ConfigError

if TYPE_CHECKING:
    from taichi_chaff.scenario.schema import Scenario

NAME = "camera.yaml"
# ``sight`` below: a ``render.renderer.Sight`` (eye, view axes, focal length in pixels, camera)


def image_points(sight, pos: np.ndarray) -> np.ndarray:
    """(u, v) of each position in front of a camera through the renderer's pinhole
    (docs/rendering.md, "Geometry")."""
    d = pos - sight.eye
    depth = d @ sight.fwd
    z = np.where(depth > 0, depth, 1.0)
    w, h = sight.cam.resolution
    return np.stack([0.5 * w + sight.focal_px * (d @ sight.right) / z,
                     0.5 * h + sight.focal_px * (d @ sight.down) / z], axis=1)


def geometry(sc: Scenario, sight) -> dict:
    """Range, lens, pitch, frame rate, track direction and launch pixel of camera ``sight``."""
    i, cam = sight.index, sight.cam
    launch = np.asarray(sc.launcher.position_m, float)
    depth = float((launch - sight.eye) @ sight.fwd)
    if depth <= 0:
        raise ConfigError(f"cameras.{i}.look_at_m: the launch point lies behind the camera, so "
                          "its frames cannot be measured in metres at the track")
    d = np.asarray(sc.carrier.direction, float)
    along = float(np.degrees(np.arctan2(-(d @ sight.down), d @ sight.right)))  # CameraSpec.axes
    u, v = image_points(sight, launch[None])[0]
    return dict(range_m=depth, focal_length_m=cam.focal_length_m, pixel_pitch_m=cam.pixel_pitch_m,
                frame_rate_hz=cam.frame_rate_hz, track_direction_deg=along + 0.0,  # not -0
                launch_px=[float(u), float(v)])


def description(sc: Scenario, sight) -> dict | None:
    """The camera file's content: ``geometry``, the launch frame and the detector's gain and
    offset; None where the record does not hold the launch (start_s beyond the lead-in) or
    the launch point lies behind the camera."""
    cam = sight.cam
    launch = cam.frame_index(0.0)
    behind = (np.asarray(sc.launcher.position_m, float) - sight.eye) @ sight.fwd <= 0
    if launch < 0 or behind:
        return None
    det = cam.detector
    return dict(geometry(sc, sight), launch_frame=launch,
                gain_counts_per_w_m2_sr=det.gain_counts_per_w_m2_sr,
                offset_counts=det.offset_counts)


def write(folder: Path, desc: dict) -> None:
    text = yaml.safe_dump(desc, sort_keys=False)
    (Path(folder) / NAME).write_text("# the camera of these frames, for taichi-chaff compare --camera "
                                     "(docs/compare.md)\n" + text, encoding="utf-8")
