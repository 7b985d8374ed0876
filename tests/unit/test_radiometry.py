"""Host-side tests of the subject of tests/integration/test_radiometry.py."""

from __future__ import annotations

import numpy as np
import pytest
from radiometry_common import MW
from scipy.integrate import quad

from taichi_chaff.render import radiometry as rad
from taichi_chaff.scenario.cameras import Background, Burn, Camera, Detector

# In-band blackbody radiance over 3.7-4.8 um, W m^-2 sr^-1: the project's checked test
# vectors, computed with scipy quad (docs/rendering.md, "The chain, stage by stage").
RADIANCE_VECTORS = {300.0: 1.259, 500.0: 106.9, 700.0: 746.3, 900.0: 2241.9, 1100.0: 4589.8}


def planck_quad(t_k: float, band_um) -> float:
    """Independent reference: quadrature of Planck's law, h, c, k of CODATA 2018."""
    h, c, k = 6.62607015e-34, 299792458.0, 1.380649e-23

    def spectral(lam):
        return 2 * h * c**2 / lam**5 / np.expm1(h * c / (lam * k * t_k))

    return quad(spectral, band_um[0] * 1e-6, band_um[1] * 1e-6, epsabs=0, epsrel=1e-12)[0]


@pytest.mark.parametrize("t_k, expected", sorted(RADIANCE_VECTORS.items()))
def test_inband_radiance_matches_test_vectors(t_k, expected):
    assert rad.inband_radiance(t_k, MW) == pytest.approx(expected, rel=1e-3)
    assert rad.BandRadiance(MW)(np.array([t_k]))[0] == pytest.approx(expected, rel=1e-3)


@pytest.mark.parametrize("band", [(3.7, 4.8), (1.0, 3.0), (8.0, 12.0), (1.0, 14.0)])
def test_inband_series_equals_quadrature(band):
    temps = np.array([150.0, 300.0, 900.0, 2500.0, 5000.0])
    ref = np.array([planck_quad(t, band) for t in temps])
    np.testing.assert_allclose(rad.inband_radiance(temps, band), ref, rtol=1e-9)


def test_zero_kelvin_has_no_radiance():
    assert rad.inband_radiance(np.array([0.0]), MW)[0] == 0.0


def test_lookup_table_and_slope():
    t = np.linspace(150.0, 4999.0, 20001)
    exact = rad.inband_radiance(t, MW)
    assert np.max(np.abs(rad.BandRadiance(MW)(t) / exact - 1)) < 1e-4
    for t0 in (250.0, 300.0, 900.0):
        numeric = (rad.inband_radiance(t0 + 1e-3, MW) - rad.inband_radiance(t0 - 1e-3, MW)) / 2e-3
        assert rad.inband_radiance_slope(t0, MW) == pytest.approx(numeric, rel=1e-7)


def test_burn_phases_without_dispersion():
    b = Burn(ignition_delay_s=0.1, ignition_delay_sd_s=0, rise_s=0.2, rise_sd_s=0,
             plateau_temperature_k=900, plateau_temperature_sd_k=0, plateau_s=1.0,
             plateau_sd_s=0, decay_s=0.5, decay_sd_s=0, emissivity=0.8, emissivity_sd=0)
    d = rad.burn_draws(b, 3, seed=7)
    amb = 288.15

    def temp(t):
        return rad.burn_temperature(t, d, amb)[0]

    assert temp(0.05) == amb
    assert temp(0.2) == pytest.approx(amb + 0.5 * (900 - amb))  # half-way up the rise
    assert temp(0.3) == pytest.approx(900.0) and temp(1.3) == pytest.approx(900.0)
    assert temp(1.8) == pytest.approx(amb + (900 - amb) / np.e)  # one decay time later
    np.testing.assert_array_equal(d.emissivity, 0.8)


def test_burn_draws_are_seeded_per_chaff_and_clipped():
    b = Burn()
    d10, d100 = rad.burn_draws(b, 10, 3), rad.burn_draws(b, 100, 3)
    np.testing.assert_array_equal(d10.plateau_k, d100.plateau_k[:10])  # row i = chaff i
    assert not np.array_equal(d10.plateau_k, rad.burn_draws(b, 10, 4).plateau_k)
    big = rad.burn_draws(Burn(emissivity_sd=1.0, rise_sd_s=1.0), 2000, 1)
    assert big.emissivity.min() >= 0 and big.emissivity.max() <= 1 and big.rise_s.min() >= 0
    assert np.std(d100.plateau_k) == pytest.approx(b.plateau_temperature_sd_k, rel=0.25)


def test_atmosphere_transmittance_path_and_background():
    atm = rad.SceneRadiometry(extinction_per_km=0.5, air_radiance=1.0, sky=0.3, ground=2.0,
                         eye_height_m=1.5)
    assert rad.transmittance(0.0, 0.5) == 1.0
    assert rad.transmittance(2000.0, 0.5) == pytest.approx(np.exp(-1.0))
    assert rad.path_radiance(1e7, 0.5, 1.0) == pytest.approx(1.0)  # opaque path: B(T_air)
    tau = np.exp(-0.5 * 0.3)
    assert rad.apparent_radiance(100.0, 300.0, atm) == pytest.approx(100 * tau + (1 - tau))
    down = np.array([[0.0, -0.005, 1.0]]) / np.hypot(0.005, 1.0)  # meets the ground at 300 m
    r_ground = 1.5 / 0.005 * np.hypot(0.005, 1.0)
    want = rad.apparent_radiance(2.0, r_ground, atm)
    assert rad.background_along(down, atm)[0] == pytest.approx(want)
    assert rad.background_along(np.array([[0.0, 0.1, 1.0]]), atm)[0] == 0.3
    no_ground = rad.SceneRadiometry(0.5, 1.0, 0.3, 2.0, eye_height_m=-np.inf)
    assert rad.background_along(down, no_ground)[0] == 0.3


def test_background_given_as_temperature_or_radiance():
    assert rad.background_level(Background(radiance_w_m2_sr=0.7), MW) == 0.7
    assert rad.background_level(Background(temperature_k=300.0), MW) == pytest.approx(1.259, rel=1e-3)


def test_netd_sigma():
    det = Detector(netd_k=0.025, netd_reference_k=300.0)
    assert rad.netd_sigma(det, MW) == pytest.approx(0.025 * rad.inband_radiance_slope(300.0, MW))


@pytest.mark.parametrize("psf", ["gaussian", "airy", "none"])
def test_psf_kernels_are_normalised_and_symmetric(psf):
    k = rad.psf_kernel(Camera(psf=psf, f_number=4.0))
    assert k.sum() == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(k, k[::-1, ::-1], atol=1e-15)
    np.testing.assert_allclose(k, k.T, atol=1e-15)
    r = k.shape[0] // 2
    assert k[r, r] == k.max()


def test_gaussian_psf_width():
    cam = Camera(psf="gaussian", psf_sigma_px=2.0)
    k = rad.psf_kernel(cam)
    x = np.arange(k.shape[0]) - k.shape[0] // 2
    var = (k.sum(axis=0) * x**2).sum()
    assert var == pytest.approx(4.0 + 1.0 / 12.0, rel=0.02)  # sigma^2 + the pixel's box
    # diffraction-equivalent default: 0.42 lambda N at the band centre
    assert rad.psf_sigma_px(Camera(f_number=2.0)) == pytest.approx(0.42 * 4.25e-6 * 2 / 15e-6)


def test_airy_kernel_spreads_with_f_number():
    narrow, wide = (rad.psf_kernel(Camera(psf="airy", f_number=n)) for n in (2.0, 8.0))
    assert wide.shape[0] > narrow.shape[0]
    rn, rw = narrow.shape[0] // 2, wide.shape[0] // 2
    assert wide[rw, rw] < narrow[rn, rn]
