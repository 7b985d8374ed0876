"""Command line ``taichi-chaff run``: a short run's directory, and every bad input
answered with one line on stderr, exit code 2, no traceback and nothing written.

Each listed case runs ``python -m taichi_chaff.cli`` in its own empty directory
(side by side, in a module fixture whose results the tests read); further cases
call ``cli.main`` in this process, where only the interpreter start differs."""

import csv
import json
import math
import shutil
from concurrent.futures import ThreadPoolExecutor

import h5py
import numpy as np
import pytest
from cli_common import (
    FAST,
    _prepare,
    check_error,
    cli,
    read_extents,
)

from helpers import NO_CAMERAS

QUICK = FAST + [a for o in NO_CAMERAS for a in ("--set", o)]  # and no rendered frames


OUTPUT_TIMES = [0.0, 0.05, 0.1]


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


def test_short_run_writes_run_directory(short_run):
    proc, out = short_run
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    for name in ("config.yaml", "provenance.json", "extents.csv", "snapshots.h5"):
        assert (out / name).is_file(), name
    assert (out / "plots").is_dir()
    assert (out / "plots" / "extents.png").stat().st_size > 1000
    assert not (out.parent / "runs").exists()  # -o was honoured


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


@pytest.mark.parametrize("name", list(ERROR_CASES))
def test_bad_input_one_line_exit_2(error_results, name):
    for (case, _), (proc, cwd) in error_results.items():
        if case == name:
            check_error(proc, cwd, ERROR_CASES[name][1])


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
