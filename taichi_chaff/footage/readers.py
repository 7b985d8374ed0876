"""Test footage and its camera description (docs/compare.md).

``read_footage`` loads a video OpenCV opens (16-bit streams exactly), a folder of 8- or
16-bit PNG/TIFF frames or a ``.npy`` stack as float32 ``(frames, height, width)``;
``load_camera`` reads the camera YAML into ``CameraSpec``. Bad input raises
``ConfigError`` with one line; a lossy 8-bit video gives a ``FootageWarning``.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Annotated, Literal

import cv2
import numpy as np
from pydantic import Field, ValidationError

from taichi_chaff.errors import ConfigError
from taichi_chaff.footage.segment import Segment
from taichi_chaff.scenario.base import Strict
from taichi_chaff.scenario.load import error_line, read_yaml_mapping

PosFloat = Annotated[float, Field(gt=0)]
FRAME_SUFFIXES = (".png", ".tif", ".tiff")


class FootageWarning(UserWarning):
    """Footage read with a loss: the CLI prints it as one line."""


class CameraSpec(Strict):
    """The imager that recorded the footage, seen from the track."""

    range_m: Annotated[float, Field(gt=0, le=1e6)]  # camera to the track
    focal_length_m: Annotated[float, Field(gt=0, le=10)]
    pixel_pitch_m: Annotated[float, Field(gt=0, le=1e-3)]
    frame_rate_hz: Annotated[float, Field(gt=0, le=1e5)]
    # Direction of the carrier's motion (+x of the track) in the image, degrees
    # counter-clockwise from image right: 0 = left to right, 180 = right to left.
    track_direction_deg: Annotated[float, Field(ge=-360, le=360)] = 0.0
    launch_frame: Annotated[int, Field(ge=0)] | Literal["auto"] = "auto"
    launch_px: tuple[float, float] | None = None  # (u, v) of the launch point; None: centre
    mask: str | None = None  # image, non-zero = pixels to ignore; relative to the YAML
    roi: tuple[Annotated[int, Field(ge=0)], Annotated[int, Field(ge=0)],
               Annotated[int, Field(ge=1)], Annotated[int, Field(ge=1)]] | None = None  # x, y, w, h
    # Radiometric calibration, counts = offset + gain L (footage/intensity.py)
    gain_counts_per_w_m2_sr: Annotated[float, Field(gt=0, le=1e8)] | None = None
    offset_counts: Annotated[float, Field(ge=0, le=65535)] | None = None
    segment: Segment = Segment()

    @property
    def metres_per_px(self) -> float:
        """Size of a pixel at the track's range (pinhole)."""
        return self.range_m * self.pixel_pitch_m / self.focal_length_m

    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors (along the track, up) in image (u right, v down) coordinates."""
        a = math.radians(self.track_direction_deg)
        return np.array([math.cos(a), -math.sin(a)]), np.array([-math.sin(a), -math.cos(a)])

    def origin(self, shape: tuple[int, int]) -> np.ndarray:
        """(u, v) of the launch point in a frame of shape (height, width)."""
        return np.array(self.launch_px if self.launch_px is not None
                        else (0.5 * shape[1], 0.5 * shape[0]))


def load_camera(path: str | Path) -> CameraSpec:
    path = Path(path)
    data = read_yaml_mapping(path, label=f"--camera {path}")
    try:
        spec = CameraSpec.model_validate(data)
    except ValidationError as err:
        raise ConfigError(f"--camera {path}: {error_line(err)}") from None
    if spec.mask is not None:  # resolved against the YAML's folder
        spec = spec.model_copy(update={"mask": str(path.parent / spec.mask)})
    return spec


def _grey(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img


def stream_bits(cap: cv2.VideoCapture) -> int:
    """Bits per sample of a video stream, from FFmpeg's raw pixel-format tag
    (``CAP_PROP_CODEC_PIXEL_FORMAT``): the last byte of MKTAG('Y' or 'G', ..., bits) of the
    high-depth grey, YUV and planar RGB formats (or the first, big-endian), 16 for 48-bit
    RGB and 64-bit RGBA; 8 for any other."""
    tag = (int(cap.get(cv2.CAP_PROP_CODEC_PIXEL_FORMAT)) & 0xFFFFFFFF).to_bytes(4, "little")
    for t in (tag, tag[::-1]):
        if t[:1] in (b"Y", b"G") and 8 < t[3] <= 16:
            return t[3]
        if (t[:3], t[3]) in ((b"RGB", 48), (b"BGR", 48), (b"RBA", 64), (b"BRA", 64)):
            return 16
    return 8


def _read_video(path: Path) -> list[np.ndarray]:
    """Every frame, grey. A stream of more than 8 bits is decoded as stored (OpenCV's RGB
    conversion would keep only the high byte) and must come out 16-bit; an 8-bit one is
    read through the RGB conversion, with a warning."""
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    bits = stream_bits(cap) if cap.isOpened() else 8
    if bits > 8:
        cap.release()
        level = cv2.utils.logging.getLogLevel()
        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)  # its note on the raw format
        try:
            cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG, [cv2.CAP_PROP_CONVERT_RGB, 0])
            frames = _frames(cap)
        finally:
            cv2.utils.logging.setLogLevel(level)
    else:
        frames = _frames(cap)
    if not frames:
        raise ConfigError(f"{path}: OpenCV cannot read any frame of this video")
    if bits > 8 and frames[0].dtype != np.uint16:
        raise ConfigError(f"{path}: the stream holds {bits}-bit samples, which OpenCV decodes only "
                          "to 8 bits here, so it cannot be read exactly; give 16-bit PNG or TIFF "
                          "frames or a 16-bit grey FFV1 video")
    if bits <= 8:
        warnings.warn(f"{path}: an 8-bit video: the counts are its 0-255 grey levels, any camera "
                      "bits beyond 8 and what a lossy codec dropped are lost (16-bit PNG or TIFF "
                      "frames, or a 16-bit grey FFV1 video, keep the counts)", FootageWarning,
                      stacklevel=3)
    return frames


def _frames(cap: cv2.VideoCapture) -> list[np.ndarray]:
    frames = []
    while cap.isOpened() and (got := cap.read())[0]:
        frames.append(_grey(got[1]))
    cap.release()
    return frames


def _read_folder(path: Path) -> list[np.ndarray]:
    files = sorted(p for p in path.iterdir() if p.suffix.lower() in FRAME_SUFFIXES)
    if not files:
        raise ConfigError(f"{path}: no PNG or TIFF frames in the folder")
    frames = []
    for p in files:
        img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
        if img is None or img.dtype not in (np.uint8, np.uint16):
            raise ConfigError(f"{p}: not an 8- or 16-bit image OpenCV can read")
        frames.append(_grey(img[..., :3] if img.ndim == 3 else img))
    return frames


def read_footage(path: str | Path) -> np.ndarray:
    """Frames as float32 (n, height, width), in the file's counts."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: footage not found")
    if path.is_dir():
        frames = _read_folder(path)
    elif path.suffix.lower() == ".npy":
        try:
            stack = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise ConfigError(f"{path}: cannot read the .npy stack ({exc})") from None
        if stack.ndim != 3 or stack.shape[0] == 0 or not np.issubdtype(stack.dtype, np.number):
            raise ConfigError(f"{path}: expected a numeric (frames, height, width) stack, "
                              f"got shape {stack.shape}")
        frames = list(stack)
    else:
        frames = _read_video(path)
    shapes = {f.shape for f in frames}
    if len(shapes) > 1:
        raise ConfigError(f"{path}: frames differ in size ({', '.join(map(str, sorted(shapes)))})")
    out = np.stack(frames).astype(np.float32)
    if not np.all(np.isfinite(out)):
        raise ConfigError(f"{path}: frames hold NaN or infinite values")
    return out


def valid_region(spec: CameraSpec, shape: tuple[int, int]) -> np.ndarray:
    """Boolean (height, width): pixels measured, after the ROI and the mask."""
    keep = np.ones(shape, bool)
    if spec.roi is not None:
        x, y, w, h = spec.roi
        if x + w > shape[1] or y + h > shape[0]:
            raise ConfigError(f"roi {list(spec.roi)}: outside the {shape[1]} x {shape[0]} frames")
        keep[:] = False
        keep[y:y + h, x:x + w] = True
    if spec.mask is not None:
        img = cv2.imread(spec.mask, cv2.IMREAD_UNCHANGED)
        if img is None:
            raise ConfigError(f"mask {spec.mask}: cannot read the image")
        if img.shape[:2] != shape:
            raise ConfigError(f"mask {spec.mask}: size {img.shape[1]} x {img.shape[0]} differs "
                              f"from the frames' {shape[1]} x {shape[0]}")
        keep &= _grey(img[..., :3] if img.ndim == 3 else img) == 0
        if not keep.any():
            raise ConfigError(f"mask {spec.mask}: excludes every pixel measured (non-zero pixels "
                              "are ignored), so there is nothing to measure")
    return keep
