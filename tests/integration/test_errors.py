"""Errors: bad input is a ``UserError`` (one line, exit 2), anything else a bug
(traceback, a request to report it, exit 1); the up-front memory and disk check
counts the bytes of the real fields."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from errors_common import assert_one_line

from helpers import run_cli, taken_after_check


@pytest.mark.parametrize("args, must_name", [
    (["bench", "--sizes", "many"], "--sizes"),
    (["bench", "--run", "--duration", "0.01"], "--duration 0.01: must be a multiple"),
    (["bench", "--run", "--duration", "0.12"], "of the output interval (0.05 s)"),
    (["bench", "--run", "--duration", "nan"], "argument --duration: 'nan': must be a finite number > 0"),
    (["bench", "--grid", "--duration", "0.2"], "--duration applies to --run only"),
    (["validate", "--seeds", "0"], "--seeds"),
    (["validate", "--set", "aero.nope=1"], "aero.nope: unknown key"),
    (["validate", "--plates", "--set", "aero.preset=physical"], "--set"),
    (["sweep", "--seeds", "0"], "--seeds"),
    (["sweep", "--workers", "-1"], "argument --workers: '-1': must be an integer >= 0"),
    (["sweep", "--connect-timeout", "nan"], "argument --connect-timeout: 'nan': must be a finite number > 0"),
    (["predict", "--members", "1"], "argument --members: '1': must be an integer >= 2"),
    (["predict", "--connect-timeout", "0"], "argument --connect-timeout: '0'"),
    (["calibrate", "--measured", "m.csv", "--fit", "aero.cx0=0:1", "--starts", "0"], "argument --starts"),
    (["calibrate", "--measured", "m.csv", "--fit", "aero.cx0=0:1", "--seeds", "2.5"], "argument --seeds"),
    (["calibrate", "--measured", "m.csv", "--fit", "aero.cx0=0:1", "--holdout-after", "-1"],
     "argument --holdout-after: '-1': must be a finite number >= 0"),
    (["validate", "--count", "1.5"], "argument --count: '1.5': must be an integer >= 1"),
    (["validate", "--plates", "--parts"], "argument --parts: not allowed with argument --plates"),
    (["validate", "--parts", "--count", "1000"], "--count, --seeds and --set apply to the paper's tables"),
    (["bench", "--numpy-max", "-1"], "argument --numpy-max"),
    (["render", "run", "--threads", "1e9x"], "argument --threads"),
])
def test_bad_options_are_one_line_exit_2(capsys, args, must_name):
    assert_one_line(*run_cli(capsys, args), must_name)


# Bytes of the Taichi fields of a 100-chaff Simulation (its chaffs, its grid and
# interference stage) against the counts, in a fresh interpreter per precision (the
# suite's Taichi runtime stays in double precision).
FIELD_BYTES = """
import json, sys
import taichi as ti
from taichi_chaff.driver import resources
from taichi_chaff.physics.solver import Simulation
from taichi_chaff.scenario.load import load_scenario

sc = load_scenario(None, ["chaff.count=100", "cameras=[]", "numerics.precision=" + sys.argv[1],
                         "packets.enabled=" + sys.argv[2]])
sim = Simulation(sc)

def nbytes(obj):  # the 0-d parameter structs, a few hundred bytes, are not counted
    return sum(v.to_numpy().nbytes for v in vars(obj).values()
               if isinstance(v, ti.Field) and v.shape != ())

print(json.dumps({
    "fields": nbytes(sim.fields),
    "counted_fields": resources.field_capacity(100)
                      * resources.chaff_field_bytes(sc.numerics.precision, sc.packets.enabled)
                      + resources.table_bytes(sc),
    "grid": nbytes(sim.grid) + nbytes(sim.wakes), "counted_grid": resources.grid_bytes(sc),
}))
"""


@pytest.mark.parametrize("precision,packets", [("f64", "false"), ("f32", "false"), ("f64", "true")])
def test_counted_bytes_match_the_simulation_fields(precision, packets):
    proc = subprocess.run([sys.executable, "-c", FIELD_BYTES, precision, packets], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    got = json.loads(proc.stdout.splitlines()[-1])
    assert got["fields"] == got["counted_fields"]
    assert got["grid"] == got["counted_grid"] > 0


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="procfs")
def test_memory_probe_reports_its_own_peak_not_its_parents():
    """The bench's memory probes read their peak since their own exec: the child of a
    process holding 800 MB reports its own, a fraction of it (getrusage's ru_maxrss,
    which Linux carries over the fork and exec, gave the parent's: docs/performance.md,
    "Large N")."""
    held = np.ones(100_000_000)  # 800 MB, touched
    code = "from taichi_chaff.bench.throughput import peak_memory_bytes; print(peak_memory_bytes())"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert 10e6 < int(proc.stdout.split()[-1]) < 0.5 * held.nbytes


@pytest.mark.parametrize("existed", [False, True])
def test_output_directory_taken_meanwhile_is_one_line(capsys, monkeypatch, tmp_path, existed):
    """Another run claims the checked -o (new, or empty) before this one writes: one line,
    exit 2, and the other run's files are left as they are."""
    from taichi_chaff import outdir

    out = tmp_path / "D"
    if existed:
        out.mkdir()
    taken_after_check(monkeypatch, outdir, out / "config.yaml")
    args = ["run", "-o", str(out), "--no-progress", "--set", "chaff.count=10", "--set", "cameras=[]"]
    assert_one_line(*run_cli(capsys, args), "holds the files of another run")
    assert [p.name for p in out.iterdir()] == ["config.yaml"]
    assert (out / "config.yaml").read_text() == "theirs"


def test_two_runs_started_together_one_wins(tmp_path):
    """Two `run -o D` at the same moment: one writes D, the other is one line, exit 2."""
    args = [sys.executable, "-m", "taichi_chaff.cli", "run", "-o", "D", "--no-progress", "-q",
            "--set", "chaff.count=10", "--set", "cameras=[]", "--set", "time.duration_s=0.1",
            "--set", "interference.enabled=false"]
    procs = [subprocess.Popen(args, cwd=tmp_path, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = sorted((p.wait(timeout=300), p.stderr.read()) for p in procs)
    assert [rc for rc, _ in results] == [0, 2], results
    lost = results[1][1].splitlines()
    assert len(lost) == 1 and lost[0].startswith("taichi-chaff: error: -o D: "), lost
    assert json.loads((tmp_path / "D" / "provenance.json").read_text())["interrupted"] is False


def test_a_text_file_named_mkv_is_only_the_projects_line(tmp_path):
    """OpenCV's and FFmpeg's own messages are not shown: one line, exit 2, nothing written."""
    (tmp_path / "fake.mkv").write_text("not a video\n" * 100)
    (tmp_path / "cam.yaml").write_text("range_m: 500\nfocal_length_m: 0.05\npixel_pitch_m: 1.5e-5\n"
                                       "frame_rate_hz: 100\n")
    env = {k: v for k, v in os.environ.items() if not k.startswith("OPENCV_")}
    res = subprocess.run([sys.executable, "-m", "taichi_chaff.cli", "compare", "fake.mkv", "--camera",
                          "cam.yaml", "-o", "cmp"], cwd=tmp_path, capture_output=True, text=True,
                         env=env, timeout=120)
    assert res.returncode == 2
    assert res.stderr == "taichi-chaff: error: fake.mkv: OpenCV cannot read any frame of this video\n"
    assert not (tmp_path / "cmp").exists()
