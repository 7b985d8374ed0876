"""Host-side tests of the subject of tests/integration/test_cli.py."""

import argparse
import importlib
import inspect
import json
import re
import subprocess

import h5py
import numpy as np
import pytest
import yaml
from cli_common import (
    _prepare,
    check_error,
    read_extents,
)

import taichi_chaff
from taichi_chaff.physics.launcher import initial_cloud
from taichi_chaff.scenario.load import load_scenario

from helpers import ISOLATED, run_cli

EXTENT_COLUMNS = ["t", "x_len", "y_len", "z_len", "x_span_1_99", "y_span_1_99", "z_span_1_99",
                  "cx", "cy", "cz", "grounded_frac"]


def test_short_run_config_round_trips(short_run):
    _, out = short_run
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    sc = load_scenario(cfg)  # the written config is itself a valid scenario
    assert sc.seed == 5 and sc.chaff.count == 50 and sc.time.duration_s == 0.1
    c = cfg["chaff"]
    assert sc.chaff.mass_kg == pytest.approx(
        c["density_kg_m3"] * c["thickness_m"] * c["side_a_m"] * c["side_b_m"], rel=1e-12)


def test_short_run_extents_csv(short_run):
    """Columns as documented, each row describing the snapshot of its time."""
    _, out = short_run
    rows = read_extents(out)
    assert list(rows[0].keys()) == EXTENT_COLUMNS
    with h5py.File(out / "snapshots.h5", "r") as f:
        t_snap, pos, grounded = f["t"][:], f["pos"][:], f["grounded"][:]
    assert len(rows) >= 3
    for r in rows:  # snapshots hold the output times (and camera frame times)
        k = int(np.argmin(np.abs(t_snap - float(r["t"]))))
        assert float(r["t"]) == pytest.approx(t_snap[k], abs=1e-12)
        span = pos[k].max(0) - pos[k].min(0)
        for j, ax in enumerate("xyz"):
            assert float(r[f"{ax}_len"]) == pytest.approx(span[j], rel=1e-12, abs=1e-12)
            assert float(r[f"c{ax}"]) == pytest.approx(pos[k][:, j].mean(), rel=1e-12, abs=1e-12)
            assert 0.0 <= float(r[f"{ax}_span_1_99"]) <= span[j] + 1e-12
        assert float(r["grounded_frac"]) == pytest.approx(np.mean(grounded[k] != 0), abs=1e-12)
    assert float(rows[-1]["t"]) == pytest.approx(0.1, abs=1e-12)
    assert float(rows[-1]["y_len"]) > float(rows[0]["y_len"])  # the cloud spread


def test_short_run_snapshots_h5(short_run):
    _, out = short_run
    with h5py.File(out / "snapshots.h5", "r") as f:
        shapes = {k: f[k].shape for k in ("t", "pos", "vel", "triad", "omega", "grounded")}
        pos, triad = f["pos"][:], f["triad"][:]
    s = shapes["t"][0]
    assert shapes == {"t": (s,), "pos": (s, 50, 3), "vel": (s, 50, 3), "triad": (s, 50, 3, 3),
                      "omega": (s, 50, 3), "grounded": (s, 50)}
    gram = np.einsum("snki,snkj->snij", triad, triad)
    assert np.max(np.abs(gram - np.eye(3))) < 1e-10
    # The first snapshot is the seed-5 initial cloud of sec. 4.
    cloud = initial_cloud(load_scenario(None, [*ISOLATED, "chaff.count=50", "seed=5"]))
    np.testing.assert_array_equal(pos[0], cloud.pos)
    np.testing.assert_allclose(triad[0], cloud.triad(), rtol=0, atol=1e-14)


def test_short_run_provenance(short_run):
    _, out = short_run
    prov = json.loads((out / "provenance.json").read_text())
    import taichi as ti

    assert prov["version"] == taichi_chaff.__version__
    assert prov["taichi_version"] == ".".join(map(str, ti.__version__))
    assert prov["arch"] in ("x64", "arm64")
    assert prov["seed"] == 5
    assert isinstance(prov["wall_time_s"], (int, float)) and prov["wall_time_s"] > 0


# More bad input, through cli.main in this process (same code path after the
# interpreter start; argparse errors arrive as SystemExit).
MORE_CASES = {
    "unknown-section": (["--set", "payload.mass=1"], ["payload"]),
    "wrong-type-literal": (["--set", "aero.cp_arm=sideways"], ["aero.cp_arm"]),
    "out-of-range-negative": (["--set", "chaff.side_a_m=-0.01"], ["chaff.side_a_m"]),
    "inf-in-vector": (["--set", "atmosphere.wind_m_s=[0, .inf, 0]"], ["atmosphere.wind_m_s"]),
    "negative-seed": (["--seed", "-3"], ["seed"]),
    "malformed-set-empty-key": (["--set", "=5"], ["--set"]),
    "set-into-scalar": (["--set", "chaff.count.value=3"], ["chaff.count"]),
    "bad-value-in-file": (["bad_value.yaml"], ["chaff.count"]),
    "neither-mach-nor-speed": (["--set", "carrier.mach=null"], ["carrier"]),
    "bad-threads-type": (["--threads", "two"], ["--threads"]),
    "bad-seed-type": (["--seed", "1.5"], ["--seed"]),
    "zero-threads": (["--threads", "0"], ["--threads"]),
    "bool-as-count": (["--set", "chaff.count=true"], ["chaff.count"]),
    "zero-direction": (["--set", "launcher.direction=[0, 0, 0]"], ["launcher.direction"]),
    "scaling-of-a-table-file": (["--set", "aero.table=bad.yaml", "--set",
                                 "aero.mach_scaling=prandtl_glauert"], ["aero", "mach_scaling"]),
    "bad-attitude-frame": (["--set", "launcher.attitude.frame=body"], ["launcher.attitude.frame"]),
    "interval-below-dt": (["--set", "time.output_interval_s=1e-5"], ["time.output_interval_s"]),
    "duration-not-multiple-of-interval": (["--set", "time.duration_s=0.12"],
                                          ["time.duration_s", "time.output_interval_s"]),
}


def in_process(tmp_path, monkeypatch, capsys, args):
    monkeypatch.chdir(tmp_path)
    _prepare(tmp_path)
    rc, out, err = run_cli(capsys, ["run", *args, "-o", "out", "--no-progress"])
    return subprocess.CompletedProcess([], rc, out, err)


@pytest.mark.parametrize("name", list(MORE_CASES))
def test_more_bad_input_in_process(tmp_path, monkeypatch, capsys, name):
    args, must_name = MORE_CASES[name]
    check_error(in_process(tmp_path, monkeypatch, capsys, args), tmp_path, must_name)


def test_yaml_exponent_values_accepted():
    """'--set time.dt_s=2.5e-5' (a string to YAML 1.1, no dot) is the number 2.5e-5."""
    sc = load_scenario(None, ["time.dt_s=2.5e-5", "time.output_interval_s=5e-2"])
    assert sc.time.dt_s == 2.5e-5 and sc.time.output_interval_s == 0.05


# The options whose default is a library function's: (command, option) -> (function, argument).
LIBRARY_DEFAULTS = {
    ("validate", "--count"): ("validation.report.validate", "count"),
    ("validate", "--seeds"): ("validation.report.validate", "seeds"),
    ("bench", "--steps"): ("bench.throughput.bench", "steps"),
    ("bench", "--numpy-max"): ("bench.throughput.bench", "numpy_max"),
    ("sweep", "--seeds"): ("ensembles.sweep.sweep", "seeds"),
    ("sweep", "--connect-timeout"): ("ensembles.sweep.sweep", "connect_timeout"),
    ("predict", "--members"): ("ensembles.predict.predict", "members"),
    ("predict", "--connect-timeout"): ("ensembles.predict.predict", "connect_timeout"),
    ("calibrate", "--seeds"): ("ensembles.calibrate.calibrate", "seeds"),
    ("calibrate", "--starts"): ("ensembles.calibrate.calibrate", "starts"),
}


def _library_default(function: str, argument: str):
    module, name = f"taichi_chaff.{function}".rsplit(".", 1)
    return inspect.signature(getattr(importlib.import_module(module), name)).parameters[argument].default


def test_help_states_the_library_defaults():
    """An option left to the library's default is None on the command line, and its help
    states that default; every help that states a number as the default of a None option
    is one of these."""
    from taichi_chaff.cli_options import build_parser

    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    stated = {}
    for command, parser in sub.choices.items():
        for action in parser._actions:
            number = re.search(r"\(default: ([-+.\de]+)\)$", action.help or "")
            if action.option_strings and number:
                assert action.default is None, (command, action.option_strings)
                stated[command, action.option_strings[0]] = float(number.group(1))
    assert stated.keys() == LIBRARY_DEFAULTS.keys()
    for key, (function, argument) in LIBRARY_DEFAULTS.items():
        assert stated[key] == _library_default(function, argument), key


def test_options_reach_the_library_only_when_given(capsys, monkeypatch, tmp_path):
    """`validate --count 2e2` passes count=200 (1e3 notation allowed); without the
    option the library's default applies (no count argument)."""
    calls = []
    monkeypatch.setattr("taichi_chaff.validation.report.validate", lambda out, **kw: calls.append(kw))
    for extra in (["--count", "2e2"], ["--seeds", "3"]):
        rc, _, err = run_cli(capsys, ["validate", "-o", str(tmp_path / "v.md"), *extra])
        assert rc == 0, err
    assert calls[0]["count"] == 200 and "seeds" not in calls[0]
    assert calls[1]["seeds"] == 3 and "count" not in calls[1]
