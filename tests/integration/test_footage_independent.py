"""compare held to footage it did not draw (``footage_gen``: NumPy and OpenCV only): a
carrier slower than the cloud's front at first that then passes it and leaves the cloud
behind, in 16-bit PNG, FFV1 and 8-bit forms."""

from __future__ import annotations

import csv

import cv2
import numpy as np
import pytest
import yaml
from footage_gen import foil_positions, footage, write_ffv1
from footage_independent_common import SCENE

from taichi_chaff.cli import main

FROM_S = 0.1  # the cloud a few metres long


@pytest.fixture(scope="module")
def forms(tmp_path_factory):
    root = tmp_path_factory.mktemp("independent")
    c16, c8 = footage(SCENE)
    for name, frames in (("png16", c16), ("png8", c8)):
        (root / name).mkdir()
        for j, f in enumerate(frames):
            cv2.imwrite(str(root / name / f"f{j:03d}.png"), f)
    has_ffv1 = write_ffv1(root / "counts.mkv", c16, SCENE.fps)
    (root / "camera.yaml").write_text(yaml.safe_dump(dict(
        range_m=500.0, focal_length_m=0.075, pixel_pitch_m=15e-6, frame_rate_hz=SCENE.fps,
        launch_px=list(SCENE.launch_px), launch_frame=SCENE.pre_frames)))  # 0.1 m per pixel
    return root, has_ffv1


def x_errors(root, source, out) -> tuple[np.ndarray, list[dict]]:
    assert main(["compare", str(root / source), "--camera", str(root / "camera.yaml"), "-o", str(out)]) == 0
    with open(out / "compare.csv", newline="") as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    rows = [r for r in rows if r["t"] >= FROM_S - 1e-9]
    truth = np.array([np.ptp(foil_positions(SCENE, r["t"])[:, 0]) for r in rows])
    return np.array([r["x_len"] for r in rows]) / truth - 1, rows


@pytest.mark.parametrize("source", ["png16", "counts.mkv"])
def test_carrier_passing_the_front_is_never_counted_as_cloud(forms, tmp_path, source):
    root, has_ffv1 = forms
    if source == "counts.mkv" and not has_ffv1:
        pytest.skip("OpenCV's FFmpeg has no FFV1 here")
    err, rows = x_errors(root, source, tmp_path / "o")
    tracked = np.array([r["carrier_tracked"] for r in rows])
    ok = np.isfinite(err)
    assert np.mean(tracked == 1) >= 0.9 and np.array_equal(ok, tracked == 1)  # lost frames not measured
    median, p90 = np.median(np.abs(err[ok])), np.percentile(np.abs(err[ok]), 90)
    print(f"{source}: median |X error| {median:.4f}, 90th percentile {p90:.4f}")
    assert median < 0.05 and p90 < 0.10


def test_8_bit_form(forms, tmp_path):
    root, _ = forms
    err, rows = x_errors(root, "png8", tmp_path / "o")
    ok = np.isfinite(err)
    assert np.median(np.abs(err[ok])) < 0.10
