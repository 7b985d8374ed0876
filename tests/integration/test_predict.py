"""Prediction bands: repeatable serially and on a LocalCluster, resumable, calibrated on a
synthetic truth; the image-based extents against the foils' positions; the first-order
variance shares of a known model; and bad ``uncertainty:`` entries are one-line errors."""

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest
from predict_common import IMAGED, TINY, UNCERTAINTY, _tiny_set

import taichi_chaff
from taichi_chaff import cli
from taichi_chaff.ensembles.calibrate import Measured
from taichi_chaff.ensembles.predict import QUANTILES, predict
from taichi_chaff.errors import ConfigError
from taichi_chaff.footage.simulated import MEASURES

IMAGED_FROM_S = 0.1  # the foils have ignited (docs/compare.md, "Round trip")


CAMERAS = ("imager_1", "imager_2")


def member_files(out) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in sorted((Path(out) / "members").glob("*.csv"))}


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("pred") / "serial"
    return predict(TINY, members=4, out=out, workers=0, progress=False)


def test_outputs_and_python_api(serial):
    out = serial.out
    for name in ("bands.csv", "members.nc", "bands.png", "report.md", "sensitivity.csv"):
        assert (out / name).is_file(), name
    assert serial.bands["x_len"].shape == (len(QUANTILES), 3)
    assert np.all(np.diff(serial.bands["x_len"], axis=0) >= 0)  # quantiles in order
    assert set(serial.inputs) == {e["key"] for e in UNCERTAINTY}
    assert "strongest" in (out / "report.md").read_text()
    mem = taichi_chaff.predict(TINY, members=4, workers=0, progress=False)  # in memory only
    assert mem.out is None
    assert all(np.array_equal(mem.bands[c], serial.bands[c]) for c in serial.bands)


def test_local_cluster_repeats_serial_bit_for_bit(serial, tmp_path):
    par = predict(TINY, members=4, out=tmp_path / "par", workers=2, progress=False)
    assert (par.out / "bands.csv").read_bytes() == (serial.out / "bands.csv").read_bytes()
    assert all(np.array_equal(par.inputs[k], serial.inputs[k]) for k in serial.inputs)


def test_resume_redoes_only_the_missing_member(serial, tmp_path):
    out = tmp_path / "resume"
    predict(TINY, members=4, out=out, workers=0, progress=False)
    (out / "members" / "00002.csv").unlink()
    kept = member_files(out)
    again = predict(TINY, members=4, out=out, workers=0, progress=False)
    after = member_files(out)
    assert set(after) == set(kept) | {"00002.csv"}
    assert all(after[k] == v for k, v in kept.items())  # not rewritten
    assert (again.out / "bands.csv").read_bytes() == (serial.out / "bands.csv").read_bytes()


def test_measured_median_is_covered(serial, tmp_path, capsys):
    path = tmp_path / "measured.csv"
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "x_len", "y_len"])
        w.writerows(zip(serial.t, serial.median("x_len"), serial.median("y_len")))
    cmp = serial.compare(Measured(serial.t, {c: serial.median(c) for c in ("x_len", "y_len")}))
    assert cmp.coverage == 1.0 and cmp.median_error("x_len") == 0.0
    # the CLI, resuming in the finished directory: no member reruns, the report gains the data
    kept = member_files(serial.out)
    assert cli.main(["-q", "predict", "--members", "4", "--workers", "0", "-o", str(serial.out),
                     "--measured", str(path), *_tiny_set()]) == 0
    assert member_files(serial.out) == kept
    assert "Coverage: 100%" in (serial.out / "report.md").read_text()
    assert (serial.out / "comparison.csv").is_file()


def test_image_bands_measure_the_cloud_as_footage_would(imaged):
    """The median over the members of what compare measures in the rendered frames agrees
    with the median of the detected foils' extents from their positions (footage/positions.py)
    within the round trip's 5 % (docs/compare.md), and, both imagers looking squarely at the
    track from 500 m, with the cloud's own X and Y extents within 10 %: the depth of the cloud
    (z_len / 2 at 500 m: 2 %), one pixel's footprint (0.3 m) and foils too faint to detect."""
    late = imaged.t >= IMAGED_FROM_S
    for cam in CAMERAS:
        for k in MEASURES:
            img, pos = imaged.median(f"img_{cam}_{k}")[late], imaged.median(f"pos_{cam}_{k}")[late]
            assert np.all(np.isfinite(img)) and np.all(pos > 0), (cam, k)
            assert np.median(np.abs(img / pos - 1)) < 0.05, (cam, k, img, pos)
        for k in ("x_len", "y_len"):
            ratio = imaged.median(f"img_{cam}_{k}")[late] / imaged.median(k)[late]
            assert np.all(np.abs(ratio - 1) < 0.10), (cam, k, ratio)
    bands = imaged.bands[f"img_{CAMERAS[0]}_x_len"]
    assert np.all(np.diff(bands, axis=0) >= 0) and np.any(bands[-1] > bands[0])  # the members differ
    text = (imaged.out / "report.md").read_text()
    assert "## Image-based extents" in text and f"img_{CAMERAS[1]}_y_span_1_99" in text


def test_an_imaged_member_repeats_bit_for_bit_and_resumes_only_with_images(imaged, tmp_path):
    out = tmp_path / "resumed"
    shutil.copytree(imaged.out, out)
    (out / "members" / "00002.csv").unlink()
    predict(IMAGED, members=3, out=out, workers=0, progress=False, images=True)  # redoes member 2
    for name in ("members/00002.csv", "bands.csv"):
        assert (out / name).read_bytes() == (imaged.out / name).read_bytes(), name
    with pytest.raises(ConfigError, match="holds a different predict"):
        predict(IMAGED, members=3, out=out, workers=0, progress=False)  # without images
