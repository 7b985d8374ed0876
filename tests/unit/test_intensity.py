"""Host-side tests of the subject of tests/integration/test_intensity.py."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from intensity_common import BAND, EPSILON, FACE_ON, T_K, radiometry
from scipy.spatial.transform import Rotation

from taichi_chaff.cli import main
from taichi_chaff.errors import ConfigError
from taichi_chaff.footage.intensity import intensity_from_counts, radiance_from_counts
from taichi_chaff.footage.readers import load_camera
from taichi_chaff.render.radiometry import inband_radiance, netd_sigma
from taichi_chaff.scenario.cameras import DETECTOR_PRESETS, Detector
from taichi_chaff.scenario.load import load_scenario

A, B = 0.025, 0.030  # chaff sides, m


@pytest.mark.parametrize("tilt_deg", [0.0, 30.0, 60.0, 89.0])
def test_single_foil_is_emissivity_radiance_area_transmittance(tilt_deg):
    rng_m = 400.0
    triad = Rotation.from_euler("x", tilt_deg, degrees=True).as_matrix() @ FACE_ON
    row = radiometry(1).intensity(0, np.array([[0.0, 0.0, rng_m]]), triad[None], 1.0).row(1.0)
    tau = np.exp(-0.5e-3 * rng_m)
    expected = EPSILON * inband_radiance(T_K, BAND) * A * B * tau * np.cos(np.radians(tilt_deg))
    assert row["intensity_w_sr"] == pytest.approx(expected, rel=1e-9)
    assert row["in_view"] == 1 and row["detected"] == 1


def test_cloud_is_the_sum_of_its_foils():
    """Foils in and out of the 64 x 64 field, one behind the camera, at any attitude."""
    n = 40
    rng = np.random.default_rng(4)
    pos = rng.uniform([-1.0, -1.0, 60.0], [1.0, 1.0, 90.0], (n, 3))
    pos[-1, 2] = -5.0
    triad = Rotation.random(n, random_state=5).as_matrix()
    cloud = radiometry(n).intensity(0, pos, triad, 1.0).row(1.0)
    one = radiometry(1)
    foils = [one.intensity(0, pos[k:k + 1], triad[k:k + 1], 1.0).row(1.0) for k in range(n)]
    for key in ("intensity_w_sr", "detected", "in_view"):
        assert cloud[key] == pytest.approx(sum(f[key] for f in foils), rel=1e-12), key
    assert 0 < cloud["in_view"] < n - 1


def test_presets_set_what_the_yaml_does_not_give():
    def detector(spec: str) -> Detector:
        return load_scenario(None, [f"cameras=[{{detector: {spec}}}]"]).cameras[0].detector

    assert detector("{preset: none}") == Detector()  # runs without a preset are unchanged
    for name, values in DETECTOR_PRESETS.items():
        det = detector(f"{{preset: {name}}}")
        assert {k: getattr(det, k) for k in values} == values
    mixed = detector("{preset: insb_decoy, gain_counts_per_w_m2_sr: 20}")
    assert mixed.gain_counts_per_w_m2_sr == 20 and mixed.netd_k == DETECTOR_PRESETS["insb_decoy"]["netd_k"]
    again = load_scenario(load_scenario(None, ["cameras=[{detector: {preset: insb_300k}}]"]).resolved())
    assert again.cameras[0].detector == detector("{preset: insb_300k}")


def test_presets_follow_their_derivation():
    """docs/rendering.md: a 300 K scene at half of the span above the offset and 5.6
    counts of noise; a 900 K blackbody at full scale and 2.0 counts."""
    full = 2**14 - 1
    hot, room = Detector(preset="insb_decoy"), Detector(preset="insb_300k")
    span = full - room.offset_counts
    assert room.offset_counts + room.gain_counts_per_w_m2_sr * inband_radiance(300.0, BAND) == \
        pytest.approx(room.offset_counts + 0.5 * span, rel=1e-3)
    assert hot.offset_counts + hot.gain_counts_per_w_m2_sr * inband_radiance(900.0, BAND) == \
        pytest.approx(full, rel=1e-3)
    assert room.gain_counts_per_w_m2_sr * netd_sigma(room, BAND) == pytest.approx(5.63, rel=0.01)
    assert hot.gain_counts_per_w_m2_sr * netd_sigma(hot, BAND) == pytest.approx(2.02, rel=0.01)


def test_bad_preset_is_a_one_line_error(tmp_path, capsys):
    with pytest.raises(ConfigError, match=r"^cameras\.0\.detector\.preset: .*'insb_decoy'"):
        load_scenario(None, ["cameras=[{detector: {preset: insb}}]"])
    out = tmp_path / "out"
    args = ["run", "--set", "cameras=[{detector: {preset: insb}}]", "--no-progress", "-o", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert "cameras.0.detector.preset" in err and "\n" not in err and not out.exists()


def test_intensity_from_footage_needs_the_gain(tmp_path):
    base = dict(range_m=500.0, focal_length_m=0.05, pixel_pitch_m=15e-6, frame_rate_hz=100.0)
    (tmp_path / "cam.yaml").write_text(yaml.safe_dump(base))
    spec = load_camera(tmp_path / "cam.yaml")
    frame = np.ones((4, 4))
    with pytest.raises(ConfigError, match=r"^gain_counts_per_w_m2_sr: "):
        intensity_from_counts(frame, frame > 0, spec)
    (tmp_path / "cal.yaml").write_text(yaml.safe_dump(dict(base, gain_counts_per_w_m2_sr=50.0)))
    calibrated = load_camera(tmp_path / "cal.yaml")
    assert intensity_from_counts(frame, frame > 0, calibrated) == pytest.approx(
        16 / 50.0 * calibrated.metres_per_px**2, rel=1e-6)
    with pytest.raises(ConfigError, match=r"^offset_counts: "):
        radiance_from_counts(frame, calibrated)
