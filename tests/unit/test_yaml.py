"""User YAML (scenarios, camera files, ``--set``, ``--vary``): YAML 1.2 numbers and
duplicate keys refused, each naming the key and both lines."""

from __future__ import annotations

import math

import pytest

from taichi_chaff.cli import main
from taichi_chaff.ensembles.sweep import parse_vary
from taichi_chaff.errors import ConfigError
from taichi_chaff.footage.readers import load_camera
from taichi_chaff.scenario.load import apply_overrides, load_scenario, load_yaml


@pytest.mark.parametrize("text, value", [
    ("1e-5", 1e-5), ("1E5", 1e5), (".5", 0.5), ("-1.5e+3", -1500.0), ("2.", 2.0), ("1.0e-05", 1e-5),
    ("5", 5), ("-3", -3), ("017", 17), ("0o17", 15), ("0x1F", 31),
    ("true", True), ("False", False), ("null", None), ("~", None),
    # YAML 1.1 only: strings in YAML 1.2
    ("1:05", "1:05"), ("yes", "yes"), ("off", "off"), ("1_000", "1_000"), ("0b101", "0b101"),
    ("2024-01-01", "2024-01-01"),
])
def test_scalars_follow_yaml_1_2(text, value):
    got = load_yaml(text, "x")
    assert got == value and type(got) is type(value)


def test_special_floats():
    assert load_yaml("[.inf, -.inf, .NaN]", "x")[:2] == [math.inf, -math.inf]
    assert math.isnan(load_yaml(".nan", "x"))


def test_sexagesimal_set_is_not_a_number():
    with pytest.raises(ConfigError, match=r"launcher\.speed_m_s: .*'1:05'"):
        load_scenario(None, ["launcher.speed_m_s=1:05"])


def test_exponent_without_a_dot_is_a_float():
    assert apply_overrides({}, ["time.dt_s=1e-5"]) == {"time": {"dt_s": 1e-5}}
    assert type(apply_overrides({}, ["a=1e-5"])["a"]) is float


def test_duplicate_key_in_a_scenario_names_the_file_key_and_lines(tmp_path):
    path = tmp_path / "dup.yaml"
    path.write_text("chaff:\n  count: 20\ntime:\n  dt_s: 5.0e-5\n  dt_s: 1.0e-4\n")
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert str(err.value) == f"{path}: duplicate key 'dt_s' (lines 4 and 5)"


def test_duplicate_top_level_section_on_the_command_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "dup.yaml").write_text("chaff:\n  count: 20\nchaff:\n  count: 30\n")
    assert main(["run", "dup.yaml", "-o", "out", "--no-progress"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == ["taichi-chaff: error: dup.yaml: duplicate key 'chaff' (lines 1 and 3)"]
    assert not (tmp_path / "out").exists()


def test_duplicate_key_in_a_camera_yaml(tmp_path):
    path = tmp_path / "camera.yaml"
    path.write_text("range_m: 500\nfocal_length_m: 0.05\nrange_m: 600\n")
    with pytest.raises(ConfigError) as err:
        load_camera(path)
    assert str(err.value) == f"--camera {path}: duplicate key 'range_m' (lines 1 and 3)"


def test_duplicate_key_in_a_set_value():
    with pytest.raises(ConfigError, match=r"^--set atmosphere: duplicate key 'a' \(twice on line 1\)"):
        apply_overrides({}, ["atmosphere={a: 1, a: 2}"])


def test_merge_keys_may_be_overridden():
    data = load_yaml("base: &b {x: 1, y: 2}\nother:\n  <<: *b\n  y: 3\n", "x")
    assert data["other"] == {"x": 1, "y": 3}


def test_vary_range_without_its_count_names_the_form():
    with pytest.raises(ConfigError, match=r"--vary launcher\.speed_m_s=20:30: a range is lo:hi:n"):
        parse_vary("launcher.speed_m_s=20:30")
    assert parse_vary("launcher.speed_m_s=20:30:3") == ("launcher.speed_m_s", [20.0, 25.0, 30.0])
    assert parse_vary("time.dt_s=1e-5,2e-5") == ("time.dt_s", [1e-5, 2e-5])
