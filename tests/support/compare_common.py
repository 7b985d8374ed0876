"""What the compare tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import yaml

from taichi_chaff.footage.roundtrip import round_trip
from taichi_chaff.scenario.load import load_scenario

W, H, N, LAUNCH, FPS = 240, 180, 36, 8, 50.0


CAMERA = dict(range_m=500.0, focal_length_m=0.05, pixel_pitch_m=15e-6, frame_rate_hz=FPS)


LAUNCH_PX = (120.0, 90.0)


SUPER = 4  # supersampling of the drawn ellipse


def semi_axes(k: int) -> tuple[float, float]:
    """Semi-axes (px) of the cloud k frames after launch."""
    return 20.0 + 3.0 * k, 10.0 + 1.5 * k


def clean_frames() -> np.ndarray:
    """16-bit-range counts: a background gradient, an expanding elliptical cloud from the
    launch point (anti-aliased) and a hot carrier with its plume passing through it."""
    bg = 3000.0 + np.linspace(0.0, 200.0, W)[None, :] + np.zeros((H, 1))
    frames = []
    for j in range(N):
        k = j - LAUNCH
        img = bg.copy()
        if k >= 0:
            a, b = semi_axes(k)
            canvas = np.zeros((H * SUPER, W * SUPER), np.float32)
            cx, cy = LAUNCH_PX[0] * SUPER, (LAUNCH_PX[1] - 0.5 * k) * SUPER
            cv2.ellipse(canvas, (round(cx), round(cy)), (round(a * SUPER), round(b * SUPER)),
                        0, 0, 360, 1.0, -1)
            img += 4000.0 * cv2.resize(canvas, (W, H), interpolation=cv2.INTER_AREA)
        hot = np.zeros((H, W), np.float32)
        u = int(LAUNCH_PX[0] + 8 * k)  # 8 px per frame, left to right
        cv2.ellipse(hot, (u - 8, int(LAUNCH_PX[1])), (9, 2), 0, 0, 360, 0.5, -1)  # plume
        cv2.circle(hot, (u, int(LAUNCH_PX[1])), 4, 1.0, -1)
        frames.append(img + 20000.0 * hot)
    return np.stack(frames)


def degrade(frames: np.ndarray, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    blurred = np.stack([cv2.GaussianBlur(f, (0, 0), 1.0) for f in frames])
    return np.clip(blurred + rng.normal(0.0, 15.0, frames.shape), 0, 65535).astype(np.uint16)


@pytest.fixture(scope="module")
def footage(tmp_path_factory):
    """The same degraded footage as a 16-bit PNG folder, a .npy stack and an 8-bit MJPG video."""
    root = tmp_path_factory.mktemp("footage")
    counts = degrade(clean_frames())
    (root / "png").mkdir()
    for j, f in enumerate(counts):
        cv2.imwrite(str(root / "png" / f"f{j:03d}.png"), f)
    np.save(root / "stack.npy", counts)
    video = cv2.VideoWriter(str(root / "clip.avi"), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (W, H), False)
    for f in counts:
        video.write(np.clip((f.astype(float) - 2800.0) / 30.0, 0, 255).astype(np.uint8))
    video.release()
    return root


def write_camera(path, **extra):
    path.write_text(yaml.safe_dump(dict(CAMERA, launch_px=list(LAUNCH_PX), **extra)))
    return path


# The shipped imagers' frames, their lead-in before launch as background, measured with the
# camera file written with them, at the defaults, against the foils' positions.
ROUND_TRIP_FROM_S = 0.1


def check_round_trip(run_dir, work) -> None:
    """compare on each shipped imager's frames finds the launch written with them (or a
    frame or three later, as the foils ignite) and measures the detectable foils'
    extents within 5 % (median from ROUND_TRIP_FROM_S)."""
    trips = round_trip(run_dir, work)
    assert set(trips) == {"imager_1", "imager_2"}
    for cam in load_scenario(run_dir / "config.yaml").cameras:
        trip = trips[cam.name]
        assert trip.launch == round(cam.lead_in_s * cam.frame_rate_hz)
        assert trip.launch <= trip.rows[0]["frame"] <= trip.launch + 3
        median = np.median(np.abs(trip.errors(ROUND_TRIP_FROM_S)), axis=0)
        assert np.all(median < 0.05), (cam.name, median)
