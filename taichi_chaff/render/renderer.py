"""Synthetic thermal-imager frames of the chaff cloud: host side (docs/rendering.md).

``Renderer`` turns chaff states into 16-bit counts for the scenario's cameras (the
per-chaff radiometry here with NumPy, the images on the device); ``frames.FrameWriter``
stores them under ``frames/<camera>/``. ``Radiometry``, the renderer's host side alone,
also gives each foil's radiant intensity (docs/rendering.md, "Radiant intensity").
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from taichi_chaff import runtime
from taichi_chaff.errors import ConfigError
from taichi_chaff.kernels.render import FIXED, NEAR_M, NORMAL_BITS, FrameStack, camera_types
from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.render import camera_file
from taichi_chaff.render.carrier import CarrierQuads
from taichi_chaff.render.frames import FrameWriter
from taichi_chaff.render.radiometry import (
    DETECTION_K_SIGMA,
    BandRadiance,
    SceneRadiometry,
    apparent_radiance,
    background_along,
    background_level,
    burn_draws,
    burn_temperature,
    inband_radiance,
    netd_sigma,
    noise_counts,
    psf_kernel,
)
from taichi_chaff.scenario.cameras import Camera
from taichi_chaff.scenario.schema import Scenario


def camera_basis(cam: Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit (fwd, right, down): right = fwd x up, down = fwd x right."""
    fwd = np.subtract(cam.look_at_m, cam.position_m)
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, cam.up)
    right /= np.linalg.norm(right)
    return fwd, right, np.cross(fwd, right)


def check_cameras(sc: Scenario) -> None:
    """Checks across cameras and the ground, before anything is rendered."""
    seen = set()
    for i, cam in enumerate(sc.cameras):
        if cam.name in seen:
            raise ConfigError(f"cameras.{i}.name: duplicate camera name {cam.name!r}")
        seen.add(cam.name)
        if sc.ground.enabled and cam.position_m[1] <= sc.ground.height_m:
            raise ConfigError(f"cameras.{i}.position_m: the camera is at or below the ground "
                              f"(y <= ground.height_m = {sc.ground.height_m:g})")


def check_views(sc: Scenario, pos: np.ndarray, cameras: list[int] | None = None) -> None:
    """A camera inside the cloud's bounding box (grown by half a chaff diagonal), or a
    cloud whose box centre lies behind the camera, is an error."""
    margin = 0.5 * float(np.hypot(sc.chaff.side_a_m, sc.chaff.side_b_m))
    cols = range(pos.shape[1])  # column by column: much faster than axis=0 on (N, 3)
    lo = np.array([pos[:, k].min() for k in cols]) - margin
    hi = np.array([pos[:, k].max() for k in cols]) + margin
    for i in range(len(sc.cameras)) if cameras is None else cameras:
        cam = sc.cameras[i]
        eye = np.asarray(cam.position_m)
        if np.all((lo <= eye) & (eye <= hi)):
            raise ConfigError(f"cameras.{i}.position_m: the camera is inside the chaff cloud (cloud "
                              f"box {np.round(lo, 2).tolist()} to {np.round(hi, 2).tolist()} m)")
        if (0.5 * (lo + hi) - eye) @ camera_basis(cam)[0] <= 0:
            raise ConfigError(f"cameras.{i}.look_at_m: the chaff cloud is behind the camera "
                              "(its box centre lies behind the image plane)")


def air_temperature(sc: Scenario) -> float:
    """The scene's air temperature: given, or ISA at the atmosphere's altitude."""
    atm = sc.atmosphere
    return sc.scene.air_temperature_k or isa(atm.altitude_m, atm.temperature_offset_k).temperature_k


class Sight:
    """Host-side constants of one camera: view axes, atmosphere, noise level, PSF."""

    def __init__(self, sc: Scenario, index: int, air_k: float, lookup: BandRadiance):
        cam = self.cam = sc.cameras[index]
        self.index, self.lookup = index, lookup
        self.fwd, self.right, self.down = camera_basis(cam)
        self.eye = np.asarray(cam.position_m, dtype=float)
        self.focal_px = cam.focal_length_m / cam.pixel_pitch_m
        self.sigma = netd_sigma(cam.detector, cam.band_um)
        sn, band = sc.scene, cam.band_um
        ground_y = sc.ground.height_m if sc.ground.enabled else np.inf
        path_on = sn.path_radiance == "isothermal"
        self.atm = SceneRadiometry(
            extinction_per_km=sn.extinction_per_km,
            air_radiance=float(inband_radiance(air_k, band)) if path_on else 0.0,
            sky=background_level(sn.sky, band), ground=background_level(sn.ground, band),
            eye_height_m=float(self.eye[1] - ground_y))
        self.psf = psf_kernel(cam)

    def excess(self, pos: np.ndarray, emission: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """tau L + L_path - L_background per chaff, and the depths along the view axis."""
        d = pos - self.eye
        rng = np.maximum(np.sqrt(np.einsum("ij,ij->i", d, d)), 1e-9)
        bg = background_along(d / rng[:, None], self.atm)
        return apparent_radiance(emission, rng, self.atm) - bg, d @ self.fwd


class _Camera(Sight):
    """Device constants of one camera: view, ADC, background image."""

    def __init__(self, rt, sc: Scenario, index: int, air_k: float, lookup: BandRadiance):
        super().__init__(sc, index, air_k, lookup)
        View, Adc = rt.once("camera_types", camera_types)
        cam = self.cam
        w, h = cam.resolution
        vec3 = rt.vec3
        self.view = View(eye=vec3(self.eye), right=vec3(self.right), down=vec3(self.down),
                         fwd=vec3(self.fwd), focal_px=self.focal_px, cx=0.5 * w, cy=0.5 * h,
                         half_a=0.5 * sc.chaff.side_a_m, half_b=0.5 * sc.chaff.side_b_m)
        det = cam.detector
        self.adc = Adc(gain=det.gain_counts_per_w_m2_sr, offset=det.offset_counts,
                       full=float(2**det.bits - 1), sigma=self.sigma)
        self.noise = det.netd_k > 0
        self.fixed = det.fixed_pattern.gain_rms > 0 or det.fixed_pattern.offset_rms_counts > 0
        u = (np.arange(w) + 0.5 - 0.5 * w) / self.focal_px
        v = (np.arange(h) + 0.5 - 0.5 * h) / self.focal_px
        dirs = self.fwd + u[None, :, None] * self.right + v[:, None, None] * self.down
        dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
        self.background = background_along(dirs, self.atm)  # (h, w)


INTENSITY_COLUMNS = ("t", "intensity_w_sr", "detected", "in_view")  # of FoilIntensity.row


@dataclass(frozen=True)
class FoilIntensity:
    """Each foil as one camera sees it (docs/rendering.md, "Radiant intensity")."""

    intensity_w_sr: np.ndarray  # excess apparent radiant intensity, after the atmosphere
    peak_counts: np.ndarray  # its brightest pixel above the background, before noise
    in_view: np.ndarray  # centre in front of the camera and inside the frame
    noise_counts: float  # the detector's temporal noise

    def row(self, t: float, k_sigma: float = DETECTION_K_SIGMA) -> dict:
        """The cloud: ``t``, summed intensity of the foils in view, foils detected (peak
        above ``k_sigma`` noise), foils in view."""
        seen = self.in_view
        detected = seen & (self.peak_counts > k_sigma * self.noise_counts)
        return dict(t=t, intensity_w_sr=float(self.intensity_w_sr[seen].sum()),
                    detected=int(np.count_nonzero(detected)), in_view=int(np.count_nonzero(seen)))


class Radiometry:
    """Per-chaff radiometry of a scenario's cameras (all, or the given indices) on the
    host: the burn draws and each camera's ``Sight`` (or the ``make`` of it)."""

    def __init__(self, scenario: Scenario, cameras: list[int] | None = None, make=Sight):
        sc = self.scenario = scenario
        self.burn = burn_draws(sc.burn, sc.chaff.count, sc.seed)
        self.air_k = air_temperature(sc)
        lookups: dict[tuple, BandRadiance] = {}
        self.cams: dict[int, Sight] = {}
        for i in range(len(sc.cameras)) if cameras is None else cameras:
            band = sc.cameras[i].band_um
            lookups.setdefault(band, BandRadiance(band))
            self.cams[i] = make(sc, i, self.air_k, lookups[band])

    def excess(self, index: int, pos: np.ndarray, temp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Excess apparent radiance per chaff at burn temperatures ``temp``, and depths."""
        c = self.cams[index]
        return c.excess(pos, self.burn.emissivity * c.lookup(temp))

    def intensity(self, index: int, pos: np.ndarray, triad: np.ndarray, t: float) -> FoilIntensity:
        """Per foil at time t: excess x projected area a b |nd . view| (W/sr), and the peak
        pixel: excess x image area (at most one pixel) x the PSF's peak x gain."""
        c, chaff = self.cams[index], self.scenario.chaff
        excess, depth = self.excess(index, pos, burn_temperature(t, self.burn, self.air_k))
        d = pos - c.eye
        rng = np.maximum(np.sqrt(np.einsum("ij,ij->i", d, d)), 1e-9)
        area = chaff.side_a_m * chaff.side_b_m * np.abs(np.einsum("ij,ij->i", triad[:, :, 1], d)) / rng
        front = depth > NEAR_M
        z = np.where(front, depth, 1.0)
        w, h = c.cam.resolution
        u = 0.5 * w + c.focal_px * (d @ c.right) / z
        v = 0.5 * h + c.focal_px * (d @ c.down) / z
        pixels = area * rng / z**3 * c.focal_px**2  # image area: area / R^2 over (pitch/f)^2 cos^3
        det = c.cam.detector
        return FoilIntensity(
            intensity_w_sr=excess * area,
            peak_counts=det.gain_counts_per_w_m2_sr * excess * np.minimum(pixels, 1.0) * c.psf.max(),
            in_view=front & (u >= 0) & (u < w) & (v >= 0) & (v < h),
            noise_counts=noise_counts(det, c.cam.band_um))


class Renderer(Radiometry):
    """Frames of a scenario's cameras (all, or the given indices) for N chaffs."""

    def __init__(self, scenario: Scenario, arch: str = "cpu", threads: int | None = None,
                 cameras: list[int] | None = None):
        from scipy.special import ndtri

        sc = scenario
        rt = self.rt = runtime.init(arch, sc.numerics.precision, threads)
        self.arch = rt.arch
        rt.lend(self)
        check_cameras(sc)
        super().__init__(sc, cameras, partial(_Camera, rt))
        self.seed = (sc.seed & 0xFFFFFFFF, sc.seed >> 32)
        self.slot = {i: k for k, i in enumerate(self.cams)}  # index in the device stack
        cams = list(self.cams.values())
        quantiles = ndtri((np.arange(2**NORMAL_BITS) + 0.5) / 2**NORMAL_BITS)
        self.stack = FrameStack(rt, [c.cam.resolution for c in cams], [c.psf for c in cams],
                                quantiles, [c.view for c in cams], [c.adc for c in cams],
                                [c.background for c in cams])
        self.carrier = CarrierQuads(sc, self.air_k) if sc.carrier.signature.enabled else None
        self.drawn = 0  # frames drawn so far: the stamp of the tiles drawn in a frame
        f = self.stack.acc.snode.ptr  # Taichi's cache keys hold the fields' ids
        self.first = rt.first_launch("render", (
            tuple((c.cam.resolution, c.psf.shape, c.fixed, c.noise) for c in cams),
            sc.scene.occlusion, f.id, f.get_snode_tree_id()))
        for i, c in self.cams.items():
            if c.fixed:
                fp = c.cam.detector.fixed_pattern
                with self.first.launch("fixed_pattern"):
                    self.stack.draw_fixed_pattern(self.slot[i], i, fp.gain_rms, fp.offset_rms_counts,
                                                  *self.seed)

    def floor_counts(self, index: int) -> int:
        """Counts of the darkest background pixel without noise: the preview's black level."""
        c = self.cams[index]
        return int(np.clip(np.rint(c.adc.offset + c.adc.gain * c.background.min()), 0, c.adc.full))

    def frame_writer(self, root: str | Path) -> FrameWriter:
        """A writer of this renderer's cameras' frames into ``root``, each camera's folder
        with its ``camera.yaml`` (``camera_file``)."""
        writer = FrameWriter(root, {i: c.cam for i, c in self.cams.items()},
                             {i: self.floor_counts(i) for i in self.cams})
        for c in self.cams.values():
            if (desc := camera_file.description(self.scenario, c)) is not None:
                camera_file.write(Path(root) / c.cam.name, desc)
        return writer

    def _detect(self, index: int, frame: int, occlude: bool, noise: bool) -> np.ndarray:
        c = self.cams[index]
        counts = np.empty((c.cam.resolution[1], c.cam.resolution[0]), dtype=np.uint16)
        self.stack.detect(counts, self.slot[index], index, *self.seed, frame, self.drawn,
                          noise, c.fixed, occlude)
        return counts

    def frames(self, pos: np.ndarray, triad: np.ndarray, t: float,
               cameras: list[int] | None = None) -> dict[int, np.ndarray]:
        """uint16 counts (height, width) per camera index at time t. The views are not
        checked here (``check_views``): chaffs behind a camera are simply not drawn. Before
        launch (t < 0) the chaffs are in the launcher's tube and not drawn."""
        pos = np.ascontiguousarray(pos, dtype=self.rt.np_float)
        axes = np.ascontiguousarray(triad, dtype=self.rt.np_float)
        with self.first.launch("frames"):
            return self._frames(pos, axes, t, cameras)

    def _frames(self, pos, axes, t, cameras):
        temp = burn_temperature(t, self.burn, self.air_k)
        occlude = self.scenario.scene.occlusion
        out = {}
        for i in self.cams if cameras is None else cameras:
            c, slot = self.cams[i], self.slot[i]
            excess, depth = self.excess(i, pos, temp)
            excess = excess * (t >= 0)
            p, a = pos, axes
            if self.carrier is not None:
                p, a, excess, depth = self.with_carrier(c, t, pos, axes, excess, depth)
            order = (np.argsort(depth, kind="stable").astype(np.int32) if occlude
                     else np.arange(len(p), dtype=np.int32))
            self.drawn += 1
            self.stack.rasterize(p, a, excess.astype(self.rt.np_float), order, slot, self.drawn, occlude)
            self.stack.activate(slot, self.drawn)
            self.stack.spread_psf(slot, self.drawn)
            out[i] = self._detect(i, c.cam.frame_index(t), occlude, c.noise)
        return out

    def with_carrier(self, c: Sight, t: float, pos, axes, excess, depth):
        """The chaffs' arrays with the carrier's quads as camera ``c`` sees them at time t
        appended (``carrier.CarrierQuads``)."""
        chaff = self.scenario.chaff
        cpos, caxes = self.carrier.quads(c.eye, t, chaff.side_a_m, chaff.side_b_m)
        emission = self.carrier.emissivity * c.lookup(self.carrier.temperature)
        cex, cdepth = c.excess(cpos, emission)
        f = self.rt.np_float
        return (np.concatenate([pos, cpos.astype(f)]), np.concatenate([axes, caxes.astype(f)]),
                np.concatenate([excess, cex]), np.concatenate([depth, cdepth]))

    def pre_launch(self, pos: np.ndarray, triad: np.ndarray, cameras: list[int] | None = None):
        """(camera index, t, counts) of each camera's frames before launch, in order, of
        the cloud at launch (``pos``, ``triad``)."""
        for i in self.cams if cameras is None else cameras:
            cam = self.cams[i].cam
            for k in cam.pre_launch_frames():
                t = cam.frame_time(k)
                yield i, t, self.frames(pos, triad, t, [i])[i]

    def excess_image(self, index: int) -> np.ndarray:
        """Signal of the last frame of a camera before the detector: excess apparent
        radiance per pixel, W m^-2 sr^-1 (after the PSF, if any)."""
        w, h = self.cams[index].cam.resolution
        return self.stack.spread.to_numpy()[self.slot[index], :h, :w] / FIXED


def render_frames(scenario: Scenario, state, t: float, cameras: list[int] | None = None,
                  arch: str = "cpu", threads: int | None = None) -> dict[str, np.ndarray]:
    """One-off: counts per camera name for a CloudState at time t."""
    check_views(scenario, state.pos, cameras)  # before compiling anything
    r = Renderer(scenario, arch, threads, cameras)
    frames = r.frames(state.pos, state.triad(), t, cameras)
    return {scenario.cameras[i].name: f for i, f in frames.items()}
