"""Command line ``taichi-chaff run``: a short run's directory, and every bad input
answered with one line on stderr, exit code 2, no traceback and nothing written.

Each listed case runs ``python -m taichi_chaff.cli`` in its own empty directory
(side by side, in a module fixture whose results the tests read); further cases
call ``cli.main`` in this process, where only the interpreter start differs.
"""

import argparse
import csv
import importlib
import inspect
import json
import math
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

import taichi_chaff
from taichi_chaff.physics.launcher import initial_cloud
from taichi_chaff.scenario.load import load_scenario

from helpers import ISOLATED, NO_CAMERAS, run_cli

EXTENT_COLUMNS = ["t", "x_len", "y_len", "z_len", "x_span_1_99", "y_span_1_99", "z_span_1_99",
                  "cx", "cy", "cz", "grounded_frac"]
FAST = [a for o in ISOLATED for a in ("--set", o)]  # no interference: quick to compile
QUICK = FAST + [a for o in NO_CAMERAS for a in ("--set", o)]  # and no rendered frames
OUTPUT_TIMES = [0.0, 0.05, 0.1]


def cli(args, cwd, timeout=300):
    return subprocess.run([sys.executable, "-m", "taichi_chaff.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


# ------------------------------------------------------------------ success


def test_bench_grid_prints_only_json(tmp_path):
    """`bench` output is machine-readable: stdout is one JSON document (warp's banner,
    when warp is installed, goes to stderr), and the grid rows agree with the brute force,
    down to a size whose 2N buckets would be fewer than the grid's 64."""
    res = cli(["bench", "--grid", "--sizes", "10,2000"], tmp_path)
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout)
    assert [row["n"] for row in report["grid"]] == [10, 2000]
    for row in report["grid"]:
        assert row["counts_match_brute"] and row["grid_s"] > 0 and row["brute_s"] > 0


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("ok")
    args = ["run", "--set", "time.duration_s=0.1", "--set", "chaff.count=50", "--seed", "5",
            "--set", "time.output_interval_s=0.05", "-o", "out", "--no-progress", *FAST]
    return cli(args, cwd), cwd / "out"


def test_short_run_writes_run_directory(short_run):
    proc, out = short_run
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    for name in ("config.yaml", "provenance.json", "extents.csv", "snapshots.h5"):
        assert (out / name).is_file(), name
    assert (out / "plots").is_dir()
    assert (out / "plots" / "extents.png").stat().st_size > 1000
    assert not (out.parent / "runs").exists()  # -o was honoured


def test_short_run_config_round_trips(short_run):
    _, out = short_run
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    sc = load_scenario(cfg)  # the written config is itself a valid scenario
    assert sc.seed == 5 and sc.chaff.count == 50 and sc.time.duration_s == 0.1
    c = cfg["chaff"]
    assert sc.chaff.mass_kg == pytest.approx(
        c["density_kg_m3"] * c["thickness_m"] * c["side_a_m"] * c["side_b_m"], rel=1e-12)


def read_extents(out):
    with open(out / "extents.csv", newline="") as fh:
        return list(csv.DictReader(fh))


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



@pytest.mark.parametrize("cameras", ["default", "none"])
def test_one_row_per_output_time(short_run, quick_run, cameras):
    """Rows at t = 0, 0.05, 0.1 s (output_interval_s = 0.05 s); snapshots at those
    times, plus every camera frame time (100 Hz) when the sled's imagers are on."""
    _, out = short_run if cameras == "default" else quick_run
    t_rows = [float(r["t"]) for r in read_extents(out)]
    with h5py.File(out / "snapshots.h5", "r") as f:
        t_snap = f["t"][:]
    np.testing.assert_allclose(t_rows, OUTPUT_TIMES, rtol=0, atol=1e-12)
    expected = np.arange(11) * 0.01 if cameras == "default" else OUTPUT_TIMES
    np.testing.assert_allclose(t_snap, expected, rtol=0, atol=1e-9)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """The same run without imagers."""
    cwd = tmp_path_factory.mktemp("quick")
    args = ["run", "--set", "time.duration_s=0.1", "--set", "chaff.count=50", "--seed", "5",
            "--set", "time.output_interval_s=0.05", "-o", "out", "--no-progress", *QUICK]
    proc = cli(args, cwd)
    assert proc.returncode == 0, proc.stderr
    return proc, cwd / "out"


def test_short_run_provenance(short_run):
    _, out = short_run
    prov = json.loads((out / "provenance.json").read_text())
    import taichi as ti

    assert prov["version"] == taichi_chaff.__version__
    assert prov["taichi_version"] == ".".join(map(str, ti.__version__))
    assert prov["arch"] in ("x64", "arm64")
    assert prov["seed"] == 5
    assert isinstance(prov["wall_time_s"], (int, float)) and prov["wall_time_s"] > 0


# ------------------------------------------------------------------ bad input

BAD_YAML = "chaff:\n  count: [1, 2\n"
LIST_YAML = "- chaff\n- count\n"
BAD_VALUE_YAML = "chaff:\n  count: -5\n"

# The cases listed for the command line, each in a fresh interpreter.
# id: (arguments after "run", texts of which the line must contain one)
ERROR_CASES = {
    "unknown-key": (["--set", "chaff.colour=red"], ["chaff.colour"]),
    "wrong-type": (["--set", "chaff.count=many"], ["chaff.count"]),
    "out-of-range": (["--set", "time.dt_s=0.5"], ["time.dt_s"]),
    "nan-value": (["--set", "time.dt_s=.nan"], ["time.dt_s"]),
    "missing-scenario-file": (["no_such_scenario.yaml"], ["no_such_scenario.yaml"]),
    "missing-aero-table": (["--set", "aero.table=no_such_table.csv"], ["aero.table"]),
    "malformed-set": (["--set", "chaff.count"], ["chaff.count"]),
    "invalid-yaml": (["bad.yaml"], ["bad.yaml"]),
    "top-level-not-mapping": (["list.yaml"], ["list.yaml"]),
    "mach-and-speed": (["--set", "carrier={mach: 0.7, speed_m_s: 250}"], ["carrier"]),
    "interval-not-multiple-of-dt": (["--set", "time.output_interval_s=0.00007"],
                                    ["time.output_interval_s"]),
    # 5e7 chaffs for 600 s: ~21 GiB of state and ~1e14 bytes of snapshots, so the
    # up-front memory or disk estimate refuses it on any machine.
    "huge-count": (["--set", "chaff.count=50000000", "--set", "time.duration_s=600"],
                   ["chaff.count", "output.snapshots"]),
    "bad-arch": (["--arch", "tpu"], ["--arch"]),
    "negative-threads": (["--threads", "-1"], ["--threads"]),
}
# Failing late (after the output directory is chosen): also run without -o.
LATE = {"huge-count", "unavailable-arch"}
if shutil.which("nvidia-smi") is None:
    ERROR_CASES["unavailable-arch"] = (["--arch", "cuda"], ["--arch cuda"])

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


def _prepare(cwd: Path) -> None:
    (cwd / "bad.yaml").write_text(BAD_YAML)
    (cwd / "list.yaml").write_text(LIST_YAML)
    (cwd / "bad_value.yaml").write_text(BAD_VALUE_YAML)


@pytest.fixture(scope="module")
def error_results(tmp_path_factory):
    jobs = []
    for name, (args, _) in ERROR_CASES.items():
        for with_out in ([True, False] if name in LATE else [True]):
            cwd = tmp_path_factory.mktemp(name)
            _prepare(cwd)
            extra = ["-o", "out"] if with_out else []
            jobs.append(((name, with_out), cwd, ["run", *args, *extra, "--no-progress"]))
    with ThreadPoolExecutor(max_workers=4) as pool:
        procs = list(pool.map(lambda j: cli(j[2], j[1]), jobs))
    return {key: (proc, cwd) for (key, cwd, _), proc in zip(jobs, procs)}


def check_error(proc, cwd, must_name):
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-1500:])
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].strip(), proc.stderr
    assert any(s in lines[0] for s in must_name), lines[0]
    assert not (cwd / "runs").exists() and not (cwd / "out").exists()
    leftovers = {p.name for p in cwd.iterdir()} - {"bad.yaml", "list.yaml", "bad_value.yaml"}
    assert not leftovers, leftovers


@pytest.mark.parametrize("name", list(ERROR_CASES))
def test_bad_input_one_line_exit_2(error_results, name):
    for (case, _), (proc, cwd) in error_results.items():
        if case == name:
            check_error(proc, cwd, ERROR_CASES[name][1])


def in_process(tmp_path, monkeypatch, capsys, args):
    monkeypatch.chdir(tmp_path)
    _prepare(tmp_path)
    rc, out, err = run_cli(capsys, ["run", *args, "-o", "out", "--no-progress"])
    return subprocess.CompletedProcess([], rc, out, err)


@pytest.mark.parametrize("name", list(MORE_CASES))
def test_more_bad_input_in_process(tmp_path, monkeypatch, capsys, name):
    args, must_name = MORE_CASES[name]
    check_error(in_process(tmp_path, monkeypatch, capsys, args), tmp_path, must_name)


def test_nonempty_output_directory_refused(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    proc = cli(["run", "-o", "out", "--no-progress", *QUICK], tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "-o" in lines[0]
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    assert not (tmp_path / "runs").exists()


def test_duration_shorter_than_interval_is_run_or_refused(tmp_path):
    """0.02 s with the 0.05 s output interval: refused with one line, or run to 0.02 s;
    not a run of zero steps that exits 0."""
    proc = cli(["run", "--set", "time.duration_s=0.02", "--set", "chaff.count=20", "-o", "out",
                "--no-progress", *QUICK], tmp_path)
    if proc.returncode == 2:
        assert len(proc.stderr.splitlines()) == 1 and "time." in proc.stderr
        assert not (tmp_path / "out").exists()
        return
    assert proc.returncode == 0, proc.stderr
    with open(tmp_path / "out" / "extents.csv", newline="") as fh:
        t = [float(r["t"]) for r in csv.DictReader(fh)]
    assert math.isclose(t[-1], 0.02, rel_tol=1e-9)


def test_yaml_exponent_values_accepted():
    """'--set time.dt_s=2.5e-5' (a string to YAML 1.1, no dot) is the number 2.5e-5."""
    sc = load_scenario(None, ["time.dt_s=2.5e-5", "time.output_interval_s=5e-2"])
    assert sc.time.dt_s == 2.5e-5 and sc.time.output_interval_s == 0.05


def test_bench_run_times_the_duration_asked():
    """`bench --run --duration`: the dense phase to its end, then the rest to the duration,
    with every accepted step counted (the every-step refreshes alone are 1000 steps)."""
    from taichi_chaff.bench.throughput import run_rates

    row = run_rates(64, 0.1, "cpu", None)
    assert row["dense"]["until_s"] == pytest.approx(0.05)
    assert row["sparse"]["until_s"] == pytest.approx(0.1)
    assert row["dense"]["steps_per_chaff"] >= 1000 and row["sparse"]["steps_per_chaff"] >= 125
    assert row["projected_2s_wall_s"] > row["dense"]["wall_s"] + row["sparse"]["wall_s"]
    times, walls = np.array(row["timeline"]).T  # at each output time, 0.05 s apart
    np.testing.assert_allclose(times, [0.05, 0.1])
    assert walls[0] >= row["dense"]["wall_s"] and walls[1] >= walls[0] + row["sparse"]["wall_s"]


# ------------------------------------------------------------------ defaults of the libraries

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
