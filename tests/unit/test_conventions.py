"""Host-side tests of the subject of tests/integration/test_conventions.py."""

import argparse
import json
import re
from pathlib import Path

import pytest
import yaml

from taichi_chaff import cli
from taichi_chaff.driver import rundir
from taichi_chaff.scenario.load import shipped_scenarios

from helpers import run_cli

SHIPPED = ("aircraft_0p8ma", "sled_0p7ma", "sled_0p7ma_packets")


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


@pytest.mark.parametrize("args, must_name", [(["--steps", "0"], "--steps"), (["--steps", "-3"], "--steps"),
                                             (["--sizes", "1e3,0"], "--sizes"), (["--sizes", ""], "--sizes")])
def test_bench_refuses_bad_counts(capsys, args, must_name):
    rc, _, err = run_cli(capsys, ["bench", *args])
    assert_one_line(rc, err, must_name)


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
