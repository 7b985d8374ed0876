"""Scenario models of the thermal-imager renderer: cameras, chaff burn, scene.

Every default is listed with its source, or marked assumed, in docs/rendering.md.
Checks that need the cloud (a camera inside it, or the cloud behind the camera) are
made at render time (``render.check_views``).
"""

from __future__ import annotations

import math
import re
from typing import Annotated, ClassVar, Literal

from pydantic import Field, field_validator, model_validator

from taichi_chaff.scenario.base import Strict, unit

Vec3 = tuple[float, float, float]
PosFloat = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]
Temperature = Annotated[float, Field(gt=0, le=5000)]
Pixels = Annotated[int, Field(ge=1, le=16384)]

BAND_LIMITS_UM = (1.0, 14.0)  # near-IR to the end of the long-wave window
_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


class FixedPattern(Strict):
    """Residual non-uniformity after correction, drawn once per pixel."""

    gain_rms: Annotated[float, Field(ge=0, le=1)] = 0.0  # relative
    offset_rms_counts: Annotated[float, Field(ge=0, le=1e4)] = 0.0


# Named detectors: a cooled 640 x 512 InSb MWIR camera (3.7-4.8 um, 14 bits) at a
# decoy-test integration time (a 900 K blackbody filling a pixel reaches full scale)
# and at the integration time of its data-sheet NETD (a 300 K scene at half scale).
# Derivation and sources: docs/rendering.md, "Detector presets".
DETECTOR_PRESETS = {
    "none": {},
    "insb_decoy": dict(bits=14, offset_counts=1000.0, gain_counts_per_w_m2_sr=6.862, netd_k=6.4,
                       netd_reference_k=300.0),
    "insb_300k": dict(bits=14, offset_counts=1000.0, gain_counts_per_w_m2_sr=6110.0, netd_k=0.020,
                      netd_reference_k=300.0),
}


class Detector(Strict):
    """Radiance to counts: counts = offset + gain (1 + g_px) L + o_px, rounded, clipped."""

    preset: Literal["none", "insb_decoy", "insb_300k"] = Field("none", description=(
        "named detector: sets bits, gain, offset and NETD where not given (docs/rendering.md)"))
    gain_counts_per_w_m2_sr: Annotated[float, Field(gt=0, le=1e8)] = 100.0
    offset_counts: Annotated[float, Field(ge=0, le=65535)] = 1000.0
    bits: Annotated[int, Field(ge=1, le=16)] = 14
    netd_k: Annotated[float, Field(ge=0, le=10)] = 0.025  # 0: no temporal noise
    netd_reference_k: Temperature = 300.0  # scene temperature the NETD is quoted at
    fixed_pattern: FixedPattern = FixedPattern()

    @model_validator(mode="before")
    @classmethod
    def _preset(cls, data):
        """The preset's values under the keys given (an unknown name fails on ``preset``)."""
        if isinstance(data, dict) and isinstance(data.get("preset"), str):
            return {**DETECTOR_PRESETS.get(data["preset"], {}), **data}
        return data


class CameraOutput(Strict):
    preview_every: Annotated[int, Field(ge=0, le=1_000_000)] = 10  # 0: no preview PNGs
    colormap: Literal["inferno", "ironbow"] = "inferno"
    mp4: bool = True  # 8-bit false-colour preview video
    ffv1: bool = True  # lossless 16-bit video, where OpenCV's FFmpeg has FFV1


class Camera(Strict):
    """Pinhole imager; defaults: SC7700MW-like, 500 m from the sled track (sec. 5.2)."""

    name: str = "imager"
    position_m: Vec3 = (0.0, 1.5, 500.0)
    look_at_m: Vec3 = (0.0, 1.5, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    focal_length_m: Annotated[float, Field(gt=0, le=10)] = 0.05
    pixel_pitch_m: Annotated[float, Field(gt=0, le=1e-3)] = 15e-6
    resolution: tuple[Pixels, Pixels] = (640, 512)  # width, height
    band_um: tuple[float, float] = (3.7, 4.8)
    frame_rate_hz: Annotated[float, Field(gt=0, le=1e5)] = 100.0
    start_s: NonNeg = 0.0
    # frames before start_s (a whole number of frame intervals); those before launch show the
    # scene before it, the background a footage reader takes from the frames before launch
    lead_in_s: Annotated[float, Field(ge=0, le=100)] = 0.1
    f_number: Annotated[float, Field(gt=0, le=100)] = 2.0
    psf: Literal["gaussian", "airy", "none"] = "gaussian"
    psf_sigma_px: Annotated[float, Field(gt=0, le=50)] | None = None  # None: diffraction-equivalent
    detector: Detector = Detector()
    output: CameraOutput = CameraOutput()

    @field_validator("name")
    @classmethod
    def _name(cls, v):
        if not _NAME.match(v):
            raise ValueError("must be 1-64 characters from A-Z a-z 0-9 _ . - (it names a folder)")
        return v

    @field_validator("band_um")
    @classmethod
    def _band(cls, v):
        lo, hi = BAND_LIMITS_UM
        if not (lo <= v[0] < v[1] <= hi):
            raise ValueError(f"must be [low, high] with {lo:g} <= low < high <= {hi:g} um")
        return v

    @model_validator(mode="after")
    def _axes(self):
        view = tuple(b - a for a, b in zip(self.position_m, self.look_at_m))
        if math.hypot(*view) == 0:
            raise ValueError("look_at_m must differ from position_m")
        up = unit(self.up, "up")
        fwd = unit(view, "view")
        if abs(sum(u * f for u, f in zip(up, fwd))) > 1 - 1e-9:
            raise ValueError("up must not be parallel to the viewing direction")
        return self

    @model_validator(mode="after")
    def _lead_in(self):
        n = self.lead_in_s * self.frame_rate_hz
        if abs(n - round(n)) > 1e-6 * max(n, 1.0):
            raise ValueError(f"lead_in_s must be a whole number of frame intervals (1/frame_rate_hz "
                             f"= {1.0 / self.frame_rate_hz:g} s)")
        return self

    @property
    def lead_in_frames(self) -> int:
        """Frames taken before start_s."""
        return int(round(self.lead_in_s * self.frame_rate_hz))

    def frame_time(self, k: int) -> float:
        """Time of frame k: start_s + (k - lead_in_frames) / frame_rate_hz (negative before launch)."""
        return self.start_s + (k - self.lead_in_frames) / self.frame_rate_hz

    def frame_index(self, t: float) -> int:
        """Index k of the frame at time t (``frame_time``)."""
        return int(round((t - self.start_s) * self.frame_rate_hz)) + self.lead_in_frames

    def pre_launch_frames(self) -> range:
        """Indices of the frames before launch (t < 0): the first ones of the lead-in."""
        return range(sum(1 for k in range(self.lead_in_frames) if self.frame_time(k) < -1e-12))


class Burn(Strict):
    """Chaff temperature against time since launch: ignition delay, linear rise,
    plateau, exponential decay toward the air temperature; each chaff draws every
    parameter from a normal distribution (mean, sd) clipped to its physical range."""

    ignition_delay_s: NonNeg = 0.02
    ignition_delay_sd_s: NonNeg = 0.01
    rise_s: NonNeg = 0.05
    rise_sd_s: NonNeg = 0.02
    plateau_temperature_k: Temperature = 900.0
    plateau_temperature_sd_k: NonNeg = 50.0
    plateau_s: NonNeg = 1.5
    plateau_sd_s: NonNeg = 0.3
    decay_s: PosFloat = 0.5  # e-folding time
    decay_sd_s: NonNeg = 0.1
    emissivity: Annotated[float, Field(gt=0, le=1)] = 0.85
    emissivity_sd: NonNeg = 0.03


class Background(Strict):
    """A background surface: blackbody temperature or in-band radiance (give one)."""

    ONE_OF: ClassVar = (("temperature_k", "radiance_w_m2_sr"),)  # one replaces the other in an overlay

    temperature_k: Temperature | None = None
    radiance_w_m2_sr: Annotated[float, Field(ge=0, le=1e6)] | None = None

    @model_validator(mode="after")
    def _one(self):
        if (self.temperature_k is None) == (self.radiance_w_m2_sr is None):
            raise ValueError("give exactly one of temperature_k or radiance_w_m2_sr")
        return self


class Scene(Strict):
    sky: Background = Background(temperature_k=260.0)  # apparent, as seen from the camera
    ground: Background = Background(temperature_k=295.0)  # at the surface
    extinction_per_km: Annotated[float, Field(ge=0, le=100)] = 0.5  # band-averaged
    path_radiance: Literal["isothermal", "none"] = "isothermal"
    air_temperature_k: Temperature | None = None  # None: ISA at atmosphere.altitude_m
    occlusion: bool = False  # nearer chaffs hide farther ones
