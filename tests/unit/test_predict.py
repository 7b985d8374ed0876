"""Host-side tests of the subject of tests/integration/test_predict.py."""

import json

import numpy as np
import pytest
from predict_common import UNCERTAINTY, _tiny_set

from taichi_chaff import cli
from taichi_chaff.ensembles.calibrate import Measured
from taichi_chaff.ensembles.predict import QUANTILES, design, first_order
from taichi_chaff.errors import ConfigError
from taichi_chaff.scenario.load import load_scenario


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
