"""Radiometric stages one at a time: Planck in-band, burn, atmosphere, optics, detector."""

from __future__ import annotations

import numpy as np
import pytest
from radiometry_common import MW

from taichi_chaff.render import radiometry as rad
from taichi_chaff.scenario.cameras import Detector
from taichi_chaff.scenario.load import load_scenario


def _detector_renderer(**detector):
    """A 64 x 48 camera looking at a flat sky, no chaff in view."""
    from taichi_chaff.render.renderer import Renderer

    det = ", ".join(f"{k}: {v}" for k, v in detector.items())
    sc = load_scenario(None, [
        "chaff.count=1", "ground.enabled=false", "scene.sky={radiance_w_m2_sr: 1.0}",
        f"cameras=[{{name: a, resolution: [64, 48], detector: {{{det}}}}}, "
        f"{{name: b, resolution: [64, 48], detector: {{{det}}}}}]"])
    return Renderer(sc)


def test_detector_stage_alone_gain_offset_saturation_noise():
    r = _detector_renderer(gain_counts_per_w_m2_sr=1.0e5, offset_counts=100, netd_k=0.025)
    np.testing.assert_array_equal(r._detect(0, 5, False, False), 16383)  # 14-bit saturation
    r = _detector_renderer(gain_counts_per_w_m2_sr=1000.0, offset_counts=100, netd_k=0.025)
    np.testing.assert_array_equal(r._detect(0, 5, False, False), 1100)  # round(offset + gain L)
    sigma = 1000.0 * rad.netd_sigma(Detector(netd_k=0.025), MW)  # about 1.15 counts
    noisy = r._detect(0, 5, False, True).astype(float)
    quantised = np.sqrt(sigma**2 + 1.0 / 12.0)  # rounding adds a uniform variance
    assert (noisy - 1100).std() == pytest.approx(quantised, rel=0.1)
    assert abs((noisy - 1100).mean()) < 0.1 * sigma
    np.testing.assert_array_equal(noisy, r._detect(0, 5, False, True))  # keyed, reproducible
    assert not np.array_equal(noisy, r._detect(0, 6, False, True))  # another frame
    assert not np.array_equal(noisy, r._detect(1, 5, False, True))  # another camera


def test_detector_fixed_pattern():
    r = _detector_renderer(gain_counts_per_w_m2_sr=1000.0, offset_counts=100, netd_k=0,
                           fixed_pattern="{offset_rms_counts: 20.0}")
    frame = r._detect(0, 0, False, False).astype(float)
    assert frame.std() == pytest.approx(20.0, rel=0.1)
    np.testing.assert_array_equal(frame, r._detect(0, 9, False, False))  # fixed in time
