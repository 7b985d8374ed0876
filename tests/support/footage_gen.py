"""Thermal footage drawn with NumPy and OpenCV alone, none of the package's renderer
(imported as ``footage_gen``): point foils through a Gaussian PSF, a hot carrier body with
an exhaust plume moving along its own path, a background gradient and Gaussian noise,
as 16-bit counts and an 8-bit form; and a 16-bit grey FFV1 writer.

The scene: foils launched at t = 0 from the launch pixel with forward and vertical speeds
that decay exponentially (drag), so the cloud's front runs ahead, then stalls; a carrier
that approaches at constant speed before launch and accelerates after it, so it is
slower than the front at first, then passes it and leaves the cloud behind.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Scene:
    width: int = 320
    height: int = 120
    fps: float = 50.0
    m_per_px: float = 0.1
    launch_px: tuple[float, float] = (60.0, 70.0)
    pre_frames: int = 10  # before launch
    post_frames: int = 45  # from launch on
    foils: int = 300
    front_speed_m_s: float = 80.0  # fastest foil's initial forward speed
    drag_time_s: float = 0.3
    carrier_speed_m_s: float = 40.0  # at launch
    carrier_accel_m_s2: float = 30.0  # after launch
    foil_counts: float = 800.0  # peak counts of a foil before the PSF
    psf_sigma_px: float = 0.8
    noise_counts: float = 5.0
    seed: int = 7


def foil_positions(sc: Scene, t: float) -> np.ndarray:
    """(n, 2) foil positions (x forward, y up) in metres from the launch point at t >= 0."""
    rng = np.random.default_rng(sc.seed)
    vx = rng.uniform(0.0, 1.0, sc.foils) ** 0.5 * sc.front_speed_m_s
    vx[0] = sc.front_speed_m_s  # the front
    vy = rng.normal(0.0, 8.0, sc.foils)
    decay = sc.drag_time_s * (1.0 - np.exp(-t / sc.drag_time_s))
    return np.stack([vx * decay, vy * decay - 0.5 * t], axis=1)


def carrier_x(sc: Scene, t: float) -> float:
    """The carrier's centre, metres ahead of the launch point."""
    return sc.carrier_speed_m_s * t + (0.5 * sc.carrier_accel_m_s2 * t * t if t > 0 else 0.0)


def frame_time(sc: Scene, j: int) -> float:
    return (j - sc.pre_frames) / sc.fps


def draw(sc: Scene, j: int, rng: np.random.Generator) -> np.ndarray:
    """Counts (float) of frame j."""
    h, w = sc.height, sc.width
    u0, v0 = sc.launch_px
    t = frame_time(sc, j)
    signal = np.zeros((h, w), np.float64)
    if t >= 0:  # foils: bilinear splats of their counts, then the PSF
        p = foil_positions(sc, t)
        u, v = u0 + p[:, 0] / sc.m_per_px - 0.5, v0 - p[:, 1] / sc.m_per_px - 0.5
        iu, iv = np.floor(u).astype(int), np.floor(v).astype(int)
        fu, fv = u - iu, v - iv
        for du, dv, wt in ((0, 0, (1 - fu) * (1 - fv)), (1, 0, fu * (1 - fv)),
                           (0, 1, (1 - fu) * fv), (1, 1, fu * fv)):
            ok = (iu + du >= 0) & (iu + du < w) & (iv + dv >= 0) & (iv + dv < h)
            np.add.at(signal, (iv[ok] + dv, iu[ok] + du), sc.foil_counts * wt[ok])
    # carrier: a hot body 1.5 m x 0.4 m, a plume 2 m long behind it, fading
    hot = np.zeros((h * 4, w * 4), np.float32)  # drawn 4x finer, then averaged
    uc = (u0 + carrier_x(sc, t) / sc.m_per_px) * 4
    vc = v0 * 4
    half = 0.75 / sc.m_per_px * 4  # half the body's length, fine pixels
    cv2.ellipse(hot, (round(uc), round(vc)), (round(half), round(0.2 / sc.m_per_px * 4)), 0, 0, 360, 1.0, -1)
    for k in range(8):  # plume: segments behind the body, cooler and wider
        s = (k + 0.5) / 8 * 2.0 / sc.m_per_px * 4
        radius = round((0.12 + 0.03 * k) / sc.m_per_px * 4)
        cv2.circle(hot, (round(uc - half - s), round(vc)), radius, 0.8 * np.exp(-k / 3.0), -1)
    signal += 20000.0 * cv2.resize(hot, (w, h), interpolation=cv2.INTER_AREA)
    signal = cv2.GaussianBlur(signal, (0, 0), sc.psf_sigma_px)
    bg = 2000.0 + np.linspace(0.0, 150.0, w)[None, :] + np.linspace(0.0, 60.0, h)[:, None]
    return bg + signal + rng.normal(0.0, sc.noise_counts, (h, w))


def footage(sc: Scene) -> tuple[np.ndarray, np.ndarray]:
    """16-bit counts (frames, h, w) and their 8-bit form (background near 10, 255 at
    7650 counts above it)."""
    rng = np.random.default_rng(sc.seed + 1)
    counts = np.stack([draw(sc, j, rng) for j in range(sc.pre_frames + sc.post_frames)])
    c16 = np.clip(np.rint(counts), 0, 65535).astype(np.uint16)
    c8 = np.clip(np.rint((counts - 1900.0) / 30.0), 0, 255).astype(np.uint8)
    return c16, c8


def write_ffv1(path, frames: np.ndarray, fps: float) -> bool:
    """Write 16-bit grey FFV1, as the renderer does; False where OpenCV's FFmpeg lacks it."""
    h, w = frames.shape[1:]
    video = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*"FFV1"), fps, (w, h),
                            [cv2.VIDEOWRITER_PROP_DEPTH, cv2.CV_16U, cv2.VIDEOWRITER_PROP_IS_COLOR, 0])
    if not video.isOpened():
        return False
    for f in frames:
        video.write(f)
    video.release()
    return True
