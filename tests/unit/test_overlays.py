"""Overlays mean what the user said: a key of an exclusive pair given by a dict or by
``--set`` replaces the other from the layer below; ``--set`` addresses list items as
``cameras.0.key`` or ``cameras[0].key``, the spelling its errors use."""

from __future__ import annotations

import pytest

from taichi_chaff.errors import ConfigError
from taichi_chaff.scenario.load import load_scenario, merge, resolve_scenario
from taichi_chaff.scenario.schema import Scenario

from helpers import run_cli

AIRCRAFT = "aircraft_0p8ma"


def _shipped(name):
    return resolve_scenario(name)


@pytest.mark.parametrize("layer", ["dict", "set"])
def test_speed_replaces_the_mach_below(layer):
    sc = (load_scenario({"carrier": {"speed_m_s": 250.0}}) if layer == "dict"
          else load_scenario(_shipped(AIRCRAFT), ["carrier.speed_m_s=250"]))
    assert sc.carrier.speed_m_s == 250.0 and sc.carrier.mach is None
    assert sc.carrier.direction == (1.0, 0.0, 0.0)  # the rest of the section stays


@pytest.mark.parametrize("section", ["sky", "ground"])
def test_radiance_replaces_the_temperature_below(section):
    for sc in (load_scenario({"scene": {section: {"radiance_w_m2_sr": 3.0}}}),
               load_scenario(None, [f"scene.{section}.radiance_w_m2_sr=3.0"])):
        bg = getattr(sc.scene, section)
        assert bg.radiance_w_m2_sr == 3.0 and bg.temperature_k is None
    back = load_scenario({"scene": {section: {"radiance_w_m2_sr": 3.0}}},
                         [f"scene.{section}.temperature_k=250"])
    assert getattr(back.scene, section).radiance_w_m2_sr is None


def test_both_of_a_pair_in_one_layer_is_still_an_error():
    with pytest.raises(ConfigError, match="exactly one of mach or speed_m_s"):
        load_scenario({"carrier": {"mach": 0.7, "speed_m_s": 250.0}})


def test_every_exclusive_validator_has_its_pair_declared():
    """Every model whose validator says "exactly one of A or B" declares (A, B) in ONE_OF,
    so the overlays know it; found by giving both and reading the message."""
    import re

    from pydantic import BaseModel, ValidationError

    from taichi_chaff.scenario.load import section_model

    models, todo = set(), [Scenario]
    while todo:
        m = todo.pop()
        models.add(m)
        todo += [s for k in m.model_fields if (s := section_model(m, k)) and s not in models]
    found = {}
    for m in models:
        try:
            m.model_validate({})
        except ValidationError as err:
            for e in err.errors():
                if got := re.search(r"exactly one of (\w+) or (\w+)", e["msg"]):
                    found[m] = got.groups()
    for m, pair in found.items():
        assert issubclass(m, BaseModel) and pair in m.ONE_OF
    assert len(found) >= 2
    # a pair that may also be left out (carrier.wake's drag): both given is the error
    for m in {m for m in models if hasattr(m, "ONE_OF")} - set(found):
        for a, b in m.ONE_OF:
            with pytest.raises(ValidationError, match=f"one of {a} or {b}"):
                m.model_validate({a: 1.0, b: 1.0})


def test_merge_leaves_plain_sections_alone():
    assert merge({"a": {"x": 1, "y": 2}}, {"a": {"y": 3}}, None) == {"a": {"x": 1, "y": 3}}


@pytest.mark.parametrize("key", ["cameras[1].focal_length_m", "cameras.1.focal_length_m"])
def test_set_addresses_a_list_item(key):
    sc = load_scenario(None, [f"{key}=0.1"])
    assert sc.cameras[1].focal_length_m == 0.1
    assert sc.cameras[0].focal_length_m == load_scenario(None).cameras[0].focal_length_m


@pytest.mark.parametrize("args, must_name", [
    (["--set", "cameras[0].focal_length_m=0"], "cameras.0.focal_length_m: Input should be greater than 0"),
    (["--set", "cameras.0.focal_length_m=0"], "cameras.0.focal_length_m: Input should be greater than 0"),
    (["--set", "cameras.7.name=x"], "--set cameras.7.name: index 7 is out of range (the list has 2"),
    (["--set", "cameras.name=x"], "the item of a list is given by its index"),
    (["--set", "chaff.0=1"], "chaff is not a list"),
])
def test_list_item_errors_are_one_line_in_set_spelling(capsys, tmp_path, args, must_name):
    rc, out, err = run_cli(capsys, ["run", "-o", str(tmp_path / "o"), "--no-progress", *args])
    assert rc == 2 and len(err.splitlines()) == 1 and must_name in err, err
    assert not (tmp_path / "o").exists()


def test_error_spelling_is_accepted_by_set():
    """The key path an error names is one `--set` takes: setting it there fixes the error."""
    with pytest.raises(ConfigError) as exc:
        load_scenario(None, ["cameras.0.focal_length_m=0"])
    key = str(exc.value).split(":")[0]
    fixed = load_scenario(None, ["cameras.0.focal_length_m=0", f"{key}=0.05"])
    assert fixed.cameras[0].focal_length_m == 0.05
