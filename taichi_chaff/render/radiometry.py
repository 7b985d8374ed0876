"""Radiometric chain of the thermal imager, one function per stage (docs/rendering.md).

Planck in-band radiance -> burn temperature and grey body -> atmosphere
(Beer-Lambert transmittance, path radiance, background) -> optics (PSF kernel) ->
detector (NETD noise level). Geometry, the PSF convolution and the ADC itself run on
the device (kernels/render.py). Radiances are in-band, in W m^-2 sr^-1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import j1

from taichi_chaff.scenario.cameras import Background, Burn, Camera, Detector

# CODATA 2018 exact constants; C1 = 2 h c^2 (radiance form), C2 = h c / k.
H_PLANCK = 6.62607015e-34
C_LIGHT = 299792458.0
K_BOLTZMANN = 1.380649e-23
C1 = 2.0 * H_PLANCK * C_LIGHT**2
C2 = H_PLANCK * C_LIGHT / K_BOLTZMANN

# Gaussian fit to the Airy core: sigma = 0.21 lambda / NA = 0.42 lambda N
# (Zhang, Zerubia & Olivo-Marin, Appl. Opt. 46 (2007) 1819, paraxial case).
GAUSS_AIRY = 0.42
AIRY_ZERO = 1.2196698912665045  # first zero of J1(pi x) / (pi x): 1.22 lambda N
BURN_STREAM = 0xB0  # Philox key word of the burn draws, apart from the launcher's
# A foil counts as detected when its peak pixel exceeds k sigma of the detector noise,
# the single-pixel 5-sigma criterion (docs/rendering.md, "Radiant intensity").
DETECTION_K_SIGMA = 5.0


def _tail(x: np.ndarray) -> np.ndarray:
    """int_x^inf t^3 / (e^t - 1) dt by its exact series (Widger & Woodall, Bull. Am.
    Meteorol. Soc. 57 (1976) 1217): sum_n e^(-nx) (y^3 + 3y^2 + 6y + 6) / n^4, y = n x."""
    x = np.asarray(x, dtype=float)
    out = np.zeros_like(x)
    live = np.isfinite(x)
    if not live.any():
        return out
    xs = x[live]
    terms = int(min(np.ceil(37.0 / xs.min()), 5000))  # e^(-n x) < 1e-16 beyond
    e1, en, acc = np.exp(-xs), np.ones_like(xs), np.zeros_like(xs)
    for n in range(1, terms + 1):
        en = en * e1
        y = n * xs
        acc += en * (((y + 3.0) * y + 6.0) * y + 6.0) / n**4
    out[live] = acc
    return out


def _band_x(t_k, band_um):
    """x = C2 / (lambda T) at the band edges (short edge first, so x_lo > x_hi)."""
    t = np.asarray(t_k, dtype=float)
    with np.errstate(divide="ignore"):
        inv = np.where(t > 0, 1.0 / np.where(t > 0, t, 1.0), np.inf)
    return (C2 / (band_um[0] * 1e-6) * inv, C2 / (band_um[1] * 1e-6) * inv)


def inband_radiance(t_k, band_um) -> np.ndarray:
    """Blackbody radiance integrated over the band: int L_lambda(T) d lambda.

    With x = C2/(lambda T): C1 T^4 / C2^4 [F(x_long) - F(x_short)], F the series
    above (exact; tested against quadrature and the test vectors of docs/rendering.md,
    "The chain, stage by stage").
    """
    t = np.asarray(t_k, dtype=float)
    x_lo, x_hi = _band_x(t, band_um)
    return C1 * np.where(t > 0, t, 0.0) ** 4 / C2**4 * (_tail(x_hi) - _tail(x_lo))


def inband_radiance_slope(t_k, band_um) -> np.ndarray:
    """dL/dT of ``inband_radiance``: C1 T^3 / C2^4 [4 dF + g(x_long) - g(x_short)],
    g(x) = x^4 / (e^x - 1), from differentiating the closed form above."""
    t = np.asarray(t_k, dtype=float)
    x_lo, x_hi = _band_x(t, band_um)

    def g(x):
        return x**4 / np.expm1(x)

    return C1 * t**3 / C2**4 * (4.0 * (_tail(x_hi) - _tail(x_lo)) + g(x_hi) - g(x_lo))


class BandRadiance:
    """Fast ``inband_radiance`` for per-chaff use: ln L tabulated every 0.5 K from
    20 K to 5000 K with the exact series and interpolated linearly (relative error
    < 1e-4 above 150 K, tested); 0 below the table."""

    STEP_K = 0.5
    T_MIN_K = 20.0
    T_MAX_K = 5000.0

    def __init__(self, band_um):
        t = np.arange(self.T_MIN_K, self.T_MAX_K + self.STEP_K, self.STEP_K)
        self.log_l = np.log(inband_radiance(t, band_um))

    def __call__(self, t_k: np.ndarray) -> np.ndarray:
        u = (np.asarray(t_k, dtype=float) - self.T_MIN_K) / self.STEP_K
        i = np.clip(np.floor(u), 0, self.log_l.size - 2).astype(np.intp)
        log_l = self.log_l[i] + (u - i) * (self.log_l[i + 1] - self.log_l[i])
        return np.where(u >= 0, np.exp(log_l), 0.0)


def background_level(bg: Background, band_um) -> float:
    """In-band radiance of a background given by temperature or radiance."""
    if bg.radiance_w_m2_sr is not None:
        return float(bg.radiance_w_m2_sr)
    return float(inband_radiance(bg.temperature_k, band_um))


@dataclass
class BurnDraws:
    """Per-chaff burn parameters (arrays of length N)."""

    ignition_s: np.ndarray
    rise_s: np.ndarray
    plateau_k: np.ndarray
    plateau_s: np.ndarray
    decay_s: np.ndarray
    emissivity: np.ndarray


def burn_draws(burn: Burn, n: int, seed: int) -> BurnDraws:
    """Normal draws (mean, sd) clipped to the physical range, from a Philox stream
    keyed by (seed, BURN_STREAM); row i belongs to chaff i whatever N is."""
    rng = np.random.Generator(np.random.Philox(key=[seed, BURN_STREAM]))
    z = rng.standard_normal((n, 6))

    def draw(k, mean, sd, lo, hi=np.inf):
        return np.clip(mean + sd * z[:, k], lo, hi)

    b = burn
    return BurnDraws(
        ignition_s=draw(0, b.ignition_delay_s, b.ignition_delay_sd_s, 0.0),
        rise_s=draw(1, b.rise_s, b.rise_sd_s, 0.0),
        plateau_k=draw(2, b.plateau_temperature_k, b.plateau_temperature_sd_k, 1.0, 5000.0),
        plateau_s=draw(3, b.plateau_s, b.plateau_sd_s, 0.0),
        decay_s=draw(4, b.decay_s, b.decay_sd_s, 1e-6),
        emissivity=draw(5, b.emissivity, b.emissivity_sd, 0.0, 1.0),
    )


def burn_temperature(t_s: float, d: BurnDraws, ambient_k: float) -> np.ndarray:
    """T(t) per chaff: ambient until ignition, linear rise to the plateau (a step for
    a zero rise time), plateau, then T_a + (T_p - T_a) exp(-(t - t_end) / tau)."""
    since = t_s - d.ignition_s
    rise = np.clip(since / np.maximum(d.rise_s, 1e-12), 0.0, 1.0)
    after = np.maximum(since - d.rise_s - d.plateau_s, 0.0)
    return ambient_k + rise * (d.plateau_k - ambient_k) * np.exp(-after / d.decay_s)


def transmittance(range_m, extinction_per_km: float) -> np.ndarray:
    """Beer-Lambert, band-averaged: tau = exp(-beta R)."""
    return np.exp(-extinction_per_km * np.asarray(range_m, dtype=float) * 1e-3)


def path_radiance(range_m, extinction_per_km: float, air_radiance: float) -> np.ndarray:
    """Emission of a homogeneous isothermal absorbing path (Kirchhoff): (1 - tau) B(T_air)."""
    return (1.0 - transmittance(range_m, extinction_per_km)) * air_radiance


@dataclass(frozen=True)
class SceneRadiometry:
    """What the renderer needs of the scene, reduced to in-band numbers for one band."""

    extinction_per_km: float
    air_radiance: float  # B(T_air) when path radiance is on, else 0
    sky: float
    ground: float
    eye_height_m: float  # camera height above the ground plane; <= 0: no ground seen


def apparent_radiance(source, range_m, atm: SceneRadiometry) -> np.ndarray:
    """Radiance at the camera of a source at range R: tau L + L_path."""
    return (transmittance(range_m, atm.extinction_per_km) * source
            + path_radiance(range_m, atm.extinction_per_km, atm.air_radiance))


def background_along(dirs: np.ndarray, atm: SceneRadiometry) -> np.ndarray:
    """Apparent background along unit view directions (..., 3), y up: the ground plane
    (through the atmosphere) where the ray descends to it, else the sky."""
    down = -dirs[..., 1]
    hits = (down > 0) & (atm.eye_height_m > 0)
    rng = np.where(hits, atm.eye_height_m / np.where(hits, down, 1.0), 0.0)
    return np.where(hits, apparent_radiance(atm.ground, rng, atm), atm.sky)


def netd_sigma(det: Detector, band_um) -> float:
    """Temporal noise as radiance: NETD x dL/dT at the NETD's reference temperature."""
    return float(det.netd_k * inband_radiance_slope(det.netd_reference_k, band_um))


def noise_counts(det: Detector, band_um) -> float:
    """Temporal noise of a pixel in counts: NETD noise and the ADC's quantisation noise
    (a step of one count: 1/12 count^2, Widrow & Kollar, Quantization Noise, 2008)."""
    return float(np.hypot(det.gain_counts_per_w_m2_sr * netd_sigma(det, band_um), np.sqrt(1.0 / 12.0)))


def psf_sigma_px(cam: Camera) -> float:
    """Gaussian PSF width in pixels: given, or the diffraction-equivalent 0.42 lambda N."""
    if cam.psf_sigma_px is not None:
        return cam.psf_sigma_px
    return GAUSS_AIRY * _band_centre_m(cam) * cam.f_number / cam.pixel_pitch_m


def _band_centre_m(cam: Camera) -> float:
    return 0.5 * (cam.band_um[0] + cam.band_um[1]) * 1e-6


def psf_kernel(cam: Camera, subsamples: int = 15) -> np.ndarray:
    """PSF integrated over each pixel of a (2r+1)^2 window, normalised to sum 1.

    gaussian: separable erf differences; airy: [2 J1(pi rho) / (pi rho)]^2 with rho in
    units of lambda N at the band centre, averaged over subsamples^2 points per pixel,
    the window reaching three first-zero radii; none: [[1]].
    """
    if cam.psf == "none":
        return np.ones((1, 1))
    if cam.psf == "gaussian":
        from scipy.special import erf

        s = psf_sigma_px(cam)
        r = max(1, int(np.ceil(3.0 * s)))
        edges = (np.arange(-r, r + 2) - 0.5) / (s * np.sqrt(2.0))
        w1 = np.diff(0.5 * erf(edges))
        k = np.outer(w1, w1)
    else:
        scale = _band_centre_m(cam) * cam.f_number / cam.pixel_pitch_m  # lambda N in px
        r = max(1, int(np.ceil(3.0 * AIRY_ZERO * scale)))
        sub = (np.arange(subsamples) + 0.5) / subsamples - 0.5
        c = np.arange(-r, r + 1)
        x = (c[:, None] + sub[None, :]).ravel()
        rho = np.pi * np.hypot(x[:, None], x[None, :]) / scale
        with np.errstate(invalid="ignore", divide="ignore"):
            airy = np.where(rho > 0, (2.0 * j1(rho) / rho) ** 2, 1.0)
        n = 2 * r + 1
        k = airy.reshape(n, subsamples, n, subsamples).mean(axis=(1, 3))
    return k / k.sum()
