"""Radiant intensity of the cloud and the detector presets (docs/rendering.md, "Radiant
intensity", "Detector presets"): single foils against the grey-body formula, a cloud as
the sum of its foils, counts back to intensity, the run's intensity files, the presets."""

from __future__ import annotations

import csv

import h5py
import numpy as np
import pytest
from intensity_common import BAND, BURN, FACE_ON
from scipy.spatial.transform import Rotation

from taichi_chaff.driver.runner import run
from taichi_chaff.footage.intensity import intensity_from_counts, pixel_footprints, radiance_from_counts
from taichi_chaff.footage.readers import CameraSpec
from taichi_chaff.render.radiometry import netd_sigma, noise_counts
from taichi_chaff.render.renderer import INTENSITY_COLUMNS, Radiometry, Renderer, camera_basis
from taichi_chaff.scenario.cameras import Detector
from taichi_chaff.scenario.load import load_scenario

from helpers import ISOLATED


def test_counts_give_back_the_intensity():
    """Separate foils in the plane 4 m ahead of a wide-angle camera (2 mm lens, 27 degrees
    across), rendered without noise at a known gain and inverted with footage/intensity.py;
    the off-axis cos theta of the pixel footprints matters here (2 % without it)."""
    cam = ("{name: wide, position_m: [0, 0, 0], look_at_m: [0, 0, 1], resolution: [64, 64], "
           "focal_length_m: 0.002, detector: {netd_k: 0, gain_counts_per_w_m2_sr: 5}}")
    sc = load_scenario(None, ["chaff.count=16", f"cameras=[{cam}]", "ground.enabled=false", BURN])
    r = Renderer(sc)
    grid = np.array([-0.75, -0.25, 0.25, 0.75])
    pos = np.array([[x, y, 4.0] for x in grid for y in grid])
    triad = np.stack([Rotation.from_euler("zx", [z, x], degrees=True).as_matrix() @ FACE_ON
                      for z, x in np.random.default_rng(6).uniform([0, -40], [360, 40], (16, 2))])
    counts = r.frames(pos, triad, 1.0)[0].astype(float)
    hidden = np.repeat(-camera_basis(sc.cameras[0])[0][None], 16, axis=0)  # 1 m behind: not drawn
    background = r.frames(hidden, triad, 1.0)[0].astype(float)
    assert counts.max() < 2**14 - 1 and np.count_nonzero(counts != background) > 16 * 4
    spec = CameraSpec(range_m=4.0, focal_length_m=0.002, pixel_pitch_m=15e-6, frame_rate_hz=100.0,
                      gain_counts_per_w_m2_sr=5.0, offset_counts=1000.0)
    resid = counts - background
    expected = r.intensity(0, pos, triad, 1.0).row(1.0)["intensity_w_sr"]
    assert intensity_from_counts(resid, np.ones(resid.shape, bool), spec) == pytest.approx(expected, rel=0.01)
    flat = resid.sum() / 5.0 * spec.metres_per_px**2
    assert abs(flat / expected - 1) > 0.01
    sky = r.cams[0].background.mean()
    np.testing.assert_allclose(radiance_from_counts(background, spec), sky, atol=0.5 / 5.0)
    assert pixel_footprints(spec, (2, 2)).max() < spec.metres_per_px**2


def test_a_run_writes_the_intensity_of_each_camera(tmp_path):
    over = ["chaff.count=50", "time.duration_s=0.05", "time.output_interval_s=0.05", *ISOLATED,
            "cameras=[{name: c, resolution: [64, 64], focal_length_m: 0.01, "  # 48 m across at 500 m
            "output: {mp4: false, ffv1: false}}]"]
    run(None, out_dir=tmp_path / "run", overrides=over)
    with open(tmp_path / "run" / "intensity_c.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames) == INTENSITY_COLUMNS
        rows = [{k: float(v) for k, v in row.items()} for row in reader]
    np.testing.assert_allclose([r["t"] for r in rows], np.arange(6) * 0.01, atol=1e-12)
    sc = load_scenario(tmp_path / "run" / "config.yaml")
    radiometry = Radiometry(sc)
    with h5py.File(tmp_path / "run" / "snapshots.h5", "r") as f:
        for row in rows:
            k = int(np.argmin(np.abs(f["t"][:] - row["t"])))
            again = radiometry.intensity(0, f["pos"][k], f["triad"][k], row["t"]).row(row["t"])
            assert row == pytest.approx(again, rel=1e-12)
    assert rows[-1]["intensity_w_sr"] > 10 * abs(rows[0]["intensity_w_sr"])  # the foils ignite
    assert all(r["in_view"] == 50 for r in rows) and rows[-1]["detected"] > 0
    assert (tmp_path / "run" / "plots" / "intensity.png").stat().st_size > 1000


def test_presets_put_their_noise_into_the_frames():
    """The standard deviation of a uniform sky's counts is the noise with the ADC's
    quantisation, for each preset."""
    cams = ", ".join(f"{{name: {p}, resolution: [128, 128], detector: {{preset: {p}}}}}"
                     for p in ("insb_decoy", "insb_300k"))
    sc = load_scenario(None, ["chaff.count=1", f"cameras=[{cams}]", "ground.enabled=false"])
    r = Renderer(sc)
    behind = np.array([[0.0, 1.5, 501.0]])  # behind both cameras: a frame of sky
    for i, counts in r.frames(behind, FACE_ON[None], 0.5).items():
        det = sc.cameras[i].detector
        assert counts.std() == pytest.approx(noise_counts(det, BAND), rel=0.05), det.preset
    def netd_counts(det):
        return det.gain_counts_per_w_m2_sr * netd_sigma(det, BAND)

    assert netd_counts(sc.cameras[0].detector) > 10 * netd_counts(Detector())  # the default: 0.12
