"""Prediction bands: repeatable serially and on a LocalCluster, resumable, calibrated on a
synthetic truth; the image-based extents against the foils' positions; the first-order
variance shares of a known model; and bad ``uncertainty:`` entries are one-line errors."""

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import taichi_chaff
from taichi_chaff import cli
from taichi_chaff.ensembles.calibrate import Measured
from taichi_chaff.ensembles.predict import QUANTILES, design, first_order, predict
from taichi_chaff.errors import ConfigError
from taichi_chaff.footage.simulated import MEASURES
from taichi_chaff.scenario.load import load_scenario

UNCERTAINTY = [{"key": "chaff.density_kg_m3", "dist": "uniform", "low": 2500.0, "high": 3000.0},
               {"key": "launcher.speed_m_s", "dist": "normal", "mean": 25.0, "sd": 2.0},
               {"key": "launcher.stack_spacing_m", "dist": "lognormal", "median": 2e-4, "sigma": 0.5}]
# Over the sled scenario: 20 foils, no imagers, 0.02 s.
TINY = {"chaff": {"count": 20}, "cameras": [], "uncertainty": UNCERTAINTY,
        "time": {"duration_s": 0.02, "output_interval_s": 0.01}}
# Over the sled scenario with its two imagers: the reduced cloud of the compare round trip
# (tests/test_compare.py), 300 foils for 0.3 s.
IMAGED = {"chaff": {"count": 300}, "uncertainty": UNCERTAINTY, "interference": {"enabled": False},
          "time": {"duration_s": 0.3, "output_interval_s": 0.05, "dt_s": 2e-4}}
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


def _tiny_set() -> list[str]:
    """TINY as --set options, the uncertainty as one YAML flow list."""
    sets = ["chaff.count=20", "cameras=[]", "time.duration_s=0.02", "time.output_interval_s=0.01",
            f"uncertainty={json.dumps(UNCERTAINTY)}"]
    return [a for s in sets for a in ("--set", s)]


@pytest.fixture(scope="module")
def imaged(tmp_path_factory):
    out = tmp_path_factory.mktemp("pred") / "imaged"
    return predict(IMAGED, members=3, out=out, workers=0, progress=False, images=True)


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


@pytest.mark.slow
def test_image_bands_repeat_bit_for_bit_on_a_local_cluster(imaged, tmp_path):
    again = predict(IMAGED, members=3, out=tmp_path / "again", workers=2, progress=False, images=True)
    assert (again.out / "bands.csv").read_bytes() == (imaged.out / "bands.csv").read_bytes()


def test_images_need_cameras(tmp_path, capsys):
    out = tmp_path / "p"
    rc = cli.main(["predict", "--images", "--members", "4", "--workers", "0", "-o", str(out), *_tiny_set()])
    lines = capsys.readouterr().err.splitlines()
    assert rc == 2 and lines == ["taichi-chaff: error: --images: the scenario has no cameras to render"]
    assert not out.exists()


def test_first_order_shares_of_a_known_model():
    """Y = 3 u0 + 1.5 u1 + noise over a Latin hypercube of four uniform inputs: the shares
    Var(E[Y | u]) / Var(Y) are 0.75 / 0.96 = 0.78 and 0.1875 / 0.96 = 0.20 (noise variance
    0.0225), 0 for u2 and u3; the estimate's scatter is about 1/sqrt(n) = 0.022 at n = 2000."""
    from scipy.stats import qmc

    rng = np.random.default_rng(7)
    u = qmc.LatinHypercube(d=4, rng=rng).random(2000)
    y = 3.0 * u[:, 0] + 1.5 * u[:, 1] + 0.15 * rng.standard_normal(len(u))
    values = np.column_stack([y, np.ones(len(u))])  # the second "time" does not vary
    shares = first_order({f"u{j}": u[:, j] for j in range(4)}, values)
    assert np.allclose(shares[:, 0], [0.75 / 0.96, 0.1875 / 0.96, 0.0, 0.0], atol=0.07), shares[:, 0]
    assert np.all(np.isnan(shares[:, 1]))


@pytest.mark.parametrize("entry, message", [
    ({"key": "chaff.densty", "dist": "uniform", "low": 1.0, "high": 2.0}, "chaff.densty: unknown input"),
    ({"key": "chaff.count", "dist": "uniform", "low": 10.0, "high": 20.0}, "chaff.count: unknown input"),
    ({"key": "chaff.density_kg_m3", "dist": "normal", "mean": 2700.0, "sd": 1000.0},
     "chaff.density_kg_m3: range -2053.42 .. 7453.42 leaves the key's bounds"),
    ({"key": "aero.alpha_stall_deg", "dist": "uniform", "low": 25.0, "high": 35.0},
     "leaves the key's bounds"),
    ({"key": "chaff.density_kg_m3", "dist": "normal", "mean": 2700.0}, "normal needs mean, sd (missing sd)"),
    ({"key": "chaff.density_kg_m3", "dist": "uniform", "low": 1.0, "high": 2.0, "sd": 1.0},
     "uniform takes low, high only"),
])
def test_bad_entries_are_one_line_errors(entry, message, tmp_path, capsys):
    with pytest.raises(ConfigError, match="^uncertainty.0: ") as err:
        load_scenario({"uncertainty": [entry]})
    assert message in str(err.value)
    out = tmp_path / "p"
    rc = cli.main(["predict", "-o", str(out), "--set", f"uncertainty={json.dumps([entry])}"])
    lines = capsys.readouterr().err.splitlines()
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("taichi-chaff: error: uncertainty.0: ")
    assert not out.exists()


def test_no_inputs_or_twice_the_same_is_an_error():
    with pytest.raises(ConfigError, match="names no uncertain inputs"):
        design(load_scenario({"uncertainty": []}), 4)
    with pytest.raises(ConfigError, match="chaff.density_kg_m3 is given twice"):
        design(load_scenario({"uncertainty": [UNCERTAINTY[0]] * 2}), 4)


@pytest.mark.slow
def test_band_covers_a_synthetic_truth_about_90_percent(tmp_path):
    """Truths: the members of a second ensemble (another master seed), i.e. draws from the
    same uncertainty model. Over 24 truths x 2 times x 3 extents the 5-95 % band of 48
    members should hold about 88 % (a band of empirical quantiles from n = 48 covers a new
    draw with probability about 0.9 (n - 1) / (n + 1)); times and extents of one truth are
    correlated, so the tolerance is wide: 0.75 to 0.97."""
    pred = predict(TINY, members=48, workers=0, progress=False)
    truth = predict({**TINY, "seed": 2}, members=24, workers=0, progress=False)
    later = truth.t > 0
    inside = [pred.compare(Measured(truth.t[later], {c: truth.values[c][i, later]
                                                      for c in ("x_len", "y_len", "z_len")})).coverage
              for i in range(len(truth.seeds))]
    assert 0.75 <= np.mean(inside) <= 0.97


def test_measured_camera_compares_with_the_image_based_bands():
    """--measured-camera: the measured extents meet that camera's img_<camera>_* bands
    (footage against footage-like measures), not the cloud's 3-D extents."""
    from taichi_chaff.ensembles.predict import Prediction

    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 11)
    scale = rng.uniform(0.8, 1.2, (40, 1))
    values = {"x_len": 50.0 * scale * t, "y_len": 30.0 * scale * t,
              "img_imager_1_x_len": 40.0 * scale * t, "img_imager_1_y_len": 20.0 * scale * t}
    bands = {c: np.quantile(v, QUANTILES, axis=0) for c, v in values.items()}
    pred = Prediction(t, bands, values, {"chaff.density_kg_m3": scale[:, 0]}, np.arange(40))
    later = slice(1, None)
    meas = Measured(t[later], {"x_len": 40.0 * t[later], "y_len": 20.0 * t[later]})
    on_images = pred.compare(meas, "imager_1")
    assert {r["extent"] for r in on_images.rows} == {"img_imager_1_x_len", "img_imager_1_y_len"}
    assert on_images.coverage == 1.0  # the image bands' own middle
    assert pred.compare(meas).coverage == 0.0  # 20-33 % below every member's 3-D extent
    with pytest.raises(ConfigError, match="no img_imager_9_x_len"):
        pred.compare(meas, "imager_9")


@pytest.mark.parametrize("extra, message", [
    ([], "--measured-camera: needs --measured and --images"),
    (["--images"], "--measured-camera imager_9: not a camera of the scenario (imager_1, imager_2)"),
])
def test_measured_camera_errors_are_one_line(extra, message, tmp_path, capsys):
    path = tmp_path / "m.csv"
    path.write_text("t,x_len,y_len\n0.1,1.0,1.0\n0.2,2.0,2.0\n")
    name = "imager_9" if extra else "imager_1"
    args = ["predict", "--members", "2", "--workers", "0", "-o", str(tmp_path / "p"),
            "--measured-camera", name, *(["--measured", str(path)] if extra else []), *extra]
    assert cli.main(args) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not (tmp_path / "p").exists()  # nothing written
