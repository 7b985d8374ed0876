"""Command-line conventions: help with defaults and examples, shipped scenarios by name,
``python -m taichi_chaff``, ``--quiet``, bench options honoured, and the git commit of
an installed copy."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from taichi_chaff.bench import grid as bench_grid
from taichi_chaff.bench import throughput as bench
from taichi_chaff.driver import rundir

from helpers import ISOLATED, run_cli

ROOT = Path(__file__).resolve().parents[2]


TINY = [a for o in ("chaff.count=20", "cameras=[]", "time.duration_s=0.01", "time.output_interval_s=0.01",
                    *ISOLATED) for a in ("--set", o)]


def test_python_m_taichi_chaff(tmp_path):
    for args, expected in ((["--help"], "usage: taichi-chaff"), (["--version"], "taichi-chaff ")):
        proc = subprocess.run([sys.executable, "-m", "taichi_chaff", *args], cwd=tmp_path,
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.startswith(expected)


@pytest.fixture
def timed(monkeypatch):
    """The benchmarks' sizes, per section, with the timing replaced by a record."""
    sizes = {"step": [], "grid": []}

    def step(n, *args):
        sizes["step"].append(n)
        return {"n": n}

    def grid(pts, brute):
        sizes["grid"].append(len(pts))
        return {"grid_s": 1.0, "grid_f32_s": 1.0, "mean_neighbours": 20.0}

    monkeypatch.setattr(bench, "step_rates", step)
    monkeypatch.setattr(bench_grid, "time_taichi", grid)
    monkeypatch.setattr(bench_grid, "time_warp", lambda pts: None)
    return sizes


@pytest.mark.parametrize("args, step, grid", [
    (["--sizes", "1e3,2e3"], [1000, 2000], [1000, 2000]),
    (["--grid", "--sizes", "3000"], [], [3000]),
    ([], list(bench.STEP_SIZES), list(bench_grid.GRID_SIZES)),
])
def test_bench_sizes_apply_to_every_section(capsys, timed, args, step, grid):
    rc, out, err = run_cli(capsys, ["bench", *args])
    assert rc == 0, err
    assert timed == {"step": step, "grid": grid}
    assert [row["n"] for row in json.loads(out)["grid"]] == grid


def test_quiet_leaves_out_progress_and_table(capsys, tmp_path):
    rc, out, err = run_cli(capsys, ["run", *TINY, "-o", str(tmp_path / "loud")])
    assert rc == 0, err
    assert "cloud extents" in out  # without a terminal the bar is a line every 10 s (test_heartbeat)
    for where, args in (("before", ["-q", "run"]), ("after", ["run", "--quiet"])):
        rc, out, err = run_cli(capsys, [*args, *TINY, "-o", str(tmp_path / where)])
        assert rc == 0, err
        assert (out, err) == ("", "")
        assert (tmp_path / where / "extents.csv").is_file()


def test_git_commit_of_a_checkout_is_its_head():
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    assert rundir.git_commit() == head.stdout.strip()


def build_info(project: Path, tmp_path: Path) -> dict:
    """The _build_info.json that setup.py's build step writes for ``project``."""
    (tmp_path / "egg").mkdir()
    proc = subprocess.run([sys.executable, "setup.py", "-q", "egg_info", "--egg-base", str(tmp_path / "egg"),
                           "build_py", "--build-lib", str(tmp_path / "lib")], cwd=project,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads((tmp_path / "lib" / "taichi_chaff" / "_build_info.json").read_text())


def test_build_records_the_commit(tmp_path):
    expected = rundir.git_commit() if (ROOT / ".git").exists() else None
    assert build_info(ROOT, tmp_path) == {"git_commit": expected}


def test_build_outside_a_checkout_records_none(tmp_path):
    project = tmp_path / "project"
    project.mkdir()
    for name in ("setup.py", "pyproject.toml", "README.md", "taichi_chaff", "kernels", "data"):
        copy = shutil.copytree if (ROOT / name).is_dir() else shutil.copy
        copy(ROOT / name, project / name)
    assert build_info(project, tmp_path) == {"git_commit": None}
