"""Command-line conventions: help with defaults and examples, shipped scenarios by name,
``python -m taichi_chaff``, ``--quiet``, bench options honoured, and the git commit of
an installed copy."""

import argparse
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from taichi_chaff import cli
from taichi_chaff.bench import grid as bench_grid
from taichi_chaff.bench import throughput as bench
from taichi_chaff.driver import rundir
from taichi_chaff.scenario.load import shipped_scenarios

from helpers import ISOLATED, run_cli

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ("aircraft_0p8ma", "sled_0p7ma", "sled_0p7ma_packets")
TINY = [a for o in ("chaff.count=20", "cameras=[]", "time.duration_s=0.01", "time.output_interval_s=0.01",
                    *ISOLATED) for a in ("--set", o)]


def assert_one_line(rc, err, must_name):
    assert rc == 2, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("taichi-chaff: error: "), err
    assert must_name in lines[0]


def help_entries(text: str) -> dict[str, str]:
    """The options of a --help text, each on one line, by its first option string."""
    section = text.split("options:\n")[1].split("\n\n")[0]
    entries = [" ".join(e.split()) for e in re.split(r"\n(?=  -)", section)]
    return {e.split()[0].rstrip(","): e for e in entries}


def commands() -> dict[str, argparse.ArgumentParser]:
    (sub,) = [a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices


@pytest.mark.parametrize("name", list(commands()))
def test_help_gives_every_option_a_line_and_its_default(capsys, monkeypatch, name):
    monkeypatch.setenv("COLUMNS", "1000")  # one line per option
    rc, out, _ = run_cli(capsys, [name, "--help"])
    assert rc == 0
    assert "examples:\n  taichi-chaff " in out
    entries = help_entries(out)
    for action in commands()[name]._actions:
        assert action.help, action.dest
        if not action.option_strings:
            continue
        entry = entries[action.option_strings[0]]
        assert " ".join(action.help.split()) in entry
        if action.default not in (None, [], argparse.SUPPRESS) and not isinstance(action.default, bool):
            assert f"(default: {action.default})" in entry


def test_top_level_help_lists_every_command(capsys):
    rc, out, _ = run_cli(capsys, ["--help"])
    assert rc == 0 and "examples:" in out
    assert all(f"    {name} " in out for name in commands())


def test_scenarios_lists_the_shipped_ones(capsys):
    rc, out, _ = run_cli(capsys, ["scenarios"])
    assert rc == 0
    listed = dict(line.split(maxsplit=1) for line in out.splitlines())
    assert sorted(listed) == sorted(shipped_scenarios()) == list(SHIPPED)
    for name, path in shipped_scenarios().items():
        assert listed[name] == yaml.safe_load(path.read_text())["description"]


@pytest.mark.parametrize("name", SHIPPED)
def test_run_takes_a_shipped_scenario_by_name(capsys, name):
    rc, out, err = run_cli(capsys, ["run", "--print-config", name])
    assert rc == 0, err
    assert yaml.safe_load(out)["name"] == name


def test_a_scenario_path_still_works(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("sled_0p7ma").write_text("name: local\n")  # an existing file wins over the shipped name
    rc, out, err = run_cli(capsys, ["run", "--print-config", "sled_0p7ma"])
    assert rc == 0, err
    assert yaml.safe_load(out)["name"] == "local"


@pytest.mark.parametrize("command", [["run"], ["sweep"],
                                     ["calibrate", "--measured", "m.csv", "--fit", "a=0:1"]])
def test_unknown_scenario_name_is_one_line_naming_the_shipped_ones(capsys, command):
    rc, _, err = run_cli(capsys, [*command, "no_such_case"])
    assert_one_line(rc, err, "no_such_case")
    assert all(name in err for name in SHIPPED)


def test_python_m_taichi_chaff(tmp_path):
    for args, expected in ((["--help"], "usage: taichi-chaff"), (["--version"], "taichi-chaff ")):
        proc = subprocess.run([sys.executable, "-m", "taichi_chaff", *args], cwd=tmp_path,
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.startswith(expected)


@pytest.mark.parametrize("args, must_name", [(["--steps", "0"], "--steps"), (["--steps", "-3"], "--steps"),
                                             (["--sizes", "1e3,0"], "--sizes"), (["--sizes", ""], "--sizes")])
def test_bench_refuses_bad_counts(capsys, args, must_name):
    rc, _, err = run_cli(capsys, ["bench", *args])
    assert_one_line(rc, err, must_name)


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


@pytest.mark.parametrize("where", ["without git", "outside a checkout"])
def test_git_commit_falls_back_to_the_build_time_one(monkeypatch, tmp_path, where):
    if where == "without git":
        def no_git(*args, **kwargs):
            raise FileNotFoundError("git")

        monkeypatch.setattr(rundir.subprocess, "run", no_git)
    else:
        monkeypatch.setattr(rundir, "CHECKOUT", tmp_path)
    monkeypatch.setattr(rundir, "BUILD_INFO", tmp_path / "_build_info.json")
    assert rundir.git_commit() is None
    rundir.BUILD_INFO.write_text(json.dumps({"git_commit": "0123abc"}))
    assert rundir.git_commit() == "0123abc"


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
