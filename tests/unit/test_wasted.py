"""Host-side tests of the subject of tests/integration/test_wasted.py."""

from __future__ import annotations

import pytest

from helpers import run_cli


@pytest.mark.parametrize("text, must_name", [
    ("t,x_len,y_len\n0.01,1,1\n0.5,2,2\n", "beyond the run's time.duration_s (0.06 s)"),
    ("t,x_len,y_len\n0.01,1,1\n0.02,-2,2\n", "x_len has negative values"),
])
def test_calibrate_refuses_data_a_run_cannot_fit(capsys, tmp_path, text, must_name):
    (tmp_path / "m.csv").write_text(text)
    args = ["calibrate", "--measured", str(tmp_path / "m.csv"), "--fit", "aero.cx0=0:0.05",
            "--set", "time.duration_s=0.06", "--set", "time.output_interval_s=0.01",
            "-o", str(tmp_path / "o")]
    rc, out, err = run_cli(capsys, args)
    assert rc == 2 and len(err.splitlines()) == 1 and must_name in err, err
    assert not (tmp_path / "o").exists()


def test_predict_minimum_is_the_same_in_the_parser_and_the_library(capsys, tmp_path):
    from taichi_chaff import predict
    from taichi_chaff.errors import ConfigError

    rc, out, err = run_cli(capsys, ["predict", "--members", "1", "-o", str(tmp_path / "p")])
    assert rc == 2 and err == "taichi-chaff: error: argument --members: '1': must be an integer >= 2\n"
    with pytest.raises(ConfigError, match=r"^members = 1: must be an integer >= 2$"):
        predict(None, members=1)
    assert not (tmp_path / "p").exists()
