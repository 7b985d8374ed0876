"""Wasted work is named: a camera that never sees a foil, a cloud all on the ground
(the run stops there, ``time.stop_when_grounded``), measured data beyond what a run
can give, a prediction band from too few members."""

from __future__ import annotations

import csv
import json
import warnings

import numpy as np
import pytest

from taichi_chaff.driver.runner import run
from taichi_chaff.errors import RunWarning

from helpers import run_cli

# 40 foils fired at the ground from 1.5 m at 25 m/s, no air: all grounded within 0.1 s.
FALLING = ["chaff.count=40", "aero.enabled=false", "interference.enabled=false", "cameras=[]",
           "launcher.direction=[0.3, -1, 0]", "time.duration_s=1.0", "time.output_interval_s=0.05"]


def sets(overrides):
    return [a for o in overrides for a in ("--set", o)]


def _rows(path):
    return list(csv.DictReader(open(path)))


def test_a_grounded_cloud_stops_the_run_and_loses_nothing(capsys, tmp_path):
    rc, out, err = run_cli(capsys, ["run", "-o", str(tmp_path / "a"), "--no-progress", "-q", *sets(FALLING)])
    assert rc == 0
    rows = _rows(tmp_path / "a" / "extents.csv")
    t_stop = float(rows[-1]["t"])
    assert err == (f"taichi-chaff: warning: the whole cloud is on the ground at t = {t_stop:.3f} s: "
                   "the run stopped there (time.stop_when_grounded)\n")
    assert 0.0 < t_stop < 0.5
    assert float(rows[-1]["grounded_frac"]) == 1.0 and float(rows[-2]["grounded_frac"]) < 1.0
    assert json.loads((tmp_path / "a" / "provenance.json").read_text())["interrupted"] is False
    # the same run to the end: the rows it shares are the same, and the cloud on the ground
    # stays as it lay, so nothing after the stop differs
    full = run(None, overrides=[*FALLING, "time.stop_when_grounded=false"])
    assert len(full.times) == 21 and full.times[-1] == pytest.approx(1.0)
    k = len(rows)
    for c in ("x_len", "y_len", "z_len", "cx", "cy", "cz"):
        ours = np.array([float(r[c]) for r in rows])
        assert np.allclose(ours, full.extents[c][:k], rtol=1e-12, atol=0)
        assert np.all(full.extents[c][k:] == full.extents[c][k - 1])


def test_a_cloud_still_in_the_air_runs_to_the_end():
    with warnings.catch_warnings():
        warnings.simplefilter("error", RunWarning)
        res = run(None, overrides=[*FALLING[:4], "time.duration_s=0.1"])  # fired upward
    assert res.times[-1] == pytest.approx(0.1) and res.extents["grounded_frac"][-1] < 1.0


def test_a_camera_that_never_sees_a_foil_is_named(capsys, tmp_path):
    cams = ("[{name: seeing, position_m: [-1, 1.5, 30], look_at_m: [0, 1.6, 0], resolution: [32, 24], "
            "focal_length_m: 0.002}, "
            "{name: blind, position_m: [-1, 1.5, 30], look_at_m: [0, 40, 0], resolution: [32, 24], "
            "focal_length_m: 0.002}]")
    args = ["run", "-o", str(tmp_path / "a"), "--no-progress", "-q", "--set", "chaff.count=16",
            "--set", "aero.enabled=false", "--set", "time.duration_s=0.05", "--set", f"cameras={cams}"]
    rc, out, err = run_cli(capsys, args)
    assert rc == 0
    assert err == ("taichi-chaff: warning: camera blind: no foil was in its field of view at any of "
                   "its 6 frames (check its position_m and look_at_m)\n")
    seen = _rows(tmp_path / "a" / "intensity_seeing.csv")
    assert len(seen) == 6 and int(seen[0]["in_view"]) == 16  # seen at release, then gone past
    assert all(int(r["in_view"]) == 0 for r in _rows(tmp_path / "a" / "intensity_blind.csv"))


def test_predict_below_20_members_warns_that_the_band_is_rough(capsys, tmp_path):
    unc = "uncertainty=[{key: aero.cx0, dist: uniform, low: 0.01, high: 0.02}]"
    small = ["chaff.count=10", "cameras=[]", "time.duration_s=0.02", "time.output_interval_s=0.01", unc]
    rc, out, err = run_cli(capsys, ["predict", "--members", "3", "--workers", "0", "-q",
                                    "-o", str(tmp_path / "p"), *sets(small)])
    assert rc == 0 and err == ("taichi-chaff: warning: --members 3: a 5-95 % band from fewer than 20 "
                               "members is rough (its outer quantiles rest on one or two members)\n")
    from taichi_chaff.ensembles.predict import predict

    with pytest.warns(RunWarning, match="fewer than 20"):
        predict({"chaff": {"count": 10}, "cameras": [], "time": {"duration_s": 0.02,
                 "output_interval_s": 0.01}}, members=2, workers=0, overrides=[unc], progress=False)
