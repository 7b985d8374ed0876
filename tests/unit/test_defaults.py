"""Host-side tests of the subject of tests/integration/test_defaults.py."""

import copy

import pytest
import yaml
from defaults_common import SHORT, SHORT_SET

from taichi_chaff.cli import EXIT_BAD_INPUT, main
from taichi_chaff.errors import ConfigError
from taichi_chaff.scenario.load import describe, load_scenario
from taichi_chaff.scenario.schema import Scenario


def test_dict_gets_the_sled_values_it_does_not_give():
    given = copy.deepcopy(SHORT)
    sc = load_scenario(given)
    assert given == SHORT  # the caller's dict is left as it was
    assert sc == load_scenario(None, SHORT_SET)
    sled = load_scenario(None)
    assert sc.chaff.count == 50 and sc.chaff.density_kg_m3 == sled.chaff.density_kg_m3 == 2700.0
    assert (sc.aero.cp_arm, sc.aero.damping_scale) == ("reversed", 3000.0)
    assert sc.interference.combine == "product" and sc.burn == sled.burn
    # Mappings merge key by key, lists replace.
    frame = load_scenario({"launcher": {"attitude": {"frame": "ground"}}}).launcher
    assert frame.attitude.frame == "ground"
    assert frame.attitude.distribution == "uniform" and frame.stack_spacing_m == 2e-4
    one = load_scenario({"cameras": [{"name": "one"}]}).cameras
    assert [c.name for c in one] == ["one"] and one[0].focal_length_m == 0.05  # Camera default


def test_dict_keys_are_checked():
    with pytest.raises(ConfigError, match=r"^chaff\.colour: unknown key$"):
        load_scenario({"chaff": {"colour": "red"}})
    with pytest.raises(ConfigError, match=r"^payload: unknown key$"):
        load_scenario({"payload": {"mass": 1}})


def test_print_config_is_the_resolved_scenario(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--print-config"]) == 0
    text = capsys.readouterr().out
    assert Scenario.model_validate(yaml.safe_load(text)) == load_scenario(None)
    assert text == describe(load_scenario(None))
    assert "  cx0: 0.01  # cx at zero incidence" in text
    assert "# Sec. 3.2: wake interference between chaffs" in text
    assert main(["run", "--print-config", "--set", "aero.cx0=0.011", "--seed", "7"]) == 0
    printed = Scenario.model_validate(yaml.safe_load(capsys.readouterr().out))
    assert printed == load_scenario(None, ["aero.cx0=0.011", "seed=7"])
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_print_config_of_bad_input_is_one_line(capsys):
    assert main(["run", "--print-config", "--set", "aero.cx0=1"]) == EXIT_BAD_INPUT
    out, err = capsys.readouterr()
    assert out == ""
    assert err.startswith("taichi-chaff: error: aero.cx0: ") and err.count("\n") == 1


def test_presets_set_their_options_and_given_options_win():
    """aero.preset (docs/model.md, "Presets"): the shipped scenarios name the paper
    calibration; physical switches every option of the plate model; an option given
    beside a preset overrides it."""
    paper = load_scenario(None).aero
    assert paper.preset == "paper"
    assert (paper.model, paper.cp_arm, paper.damping_scale) == ("paper", "reversed", 3000.0)
    phys = load_scenario(None, ["aero.preset=physical"]).aero
    assert (phys.model, phys.cp_arm, phys.damping, phys.damping_scale, phys.stream_damping) == (
        "quasi_steady", "physical", "strip", 1.0, False)
    assert load_scenario(None, ["aero.preset=physical", "aero.damping_scale=2.0"]).aero.damping_scale == 2.0
    # The resolved scenario reloads to itself.
    assert Scenario.model_validate(load_scenario(None, ["aero.preset=physical"]).resolved()).aero == phys


@pytest.mark.parametrize("bad,must_name", [
    ("aero.preset=calibrated", "aero.preset"),
    ("aero.rotational_lift_cr=2.0", "rotational_lift_cr applies to aero.model quasi_steady only"),
    ("aero.added_mass=false", "added_mass applies to aero.model quasi_steady only"),
])
def test_bad_model_options_are_one_line_exit_2(capsys, bad, must_name):
    assert main(["run", "--print-config", "--set", bad]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert must_name in err and "\n" not in err
