"""Host-side tests of the subject of tests/integration/test_render.py."""

from __future__ import annotations

import numpy as np
import pytest

from taichi_chaff.cli import main
from taichi_chaff.driver.schedule import schedule
from taichi_chaff.errors import ConfigError
from taichi_chaff.physics.launcher import CloudState
from taichi_chaff.render.renderer import Renderer, render_frames
from taichi_chaff.scenario.load import load_scenario


def test_bad_camera_settings_are_clear_errors(capsys):
    with pytest.raises(ConfigError, match=r"^cameras\.0\.focal_length_m: .*greater than 0"):
        load_scenario(None, ["cameras=[{focal_length_m: 0}]"])
    with pytest.raises(ConfigError, match=r"^cameras\.1\.band_um: .*1 <= low < high <= 14 um"):
        load_scenario(None, ["cameras=[{name: a}, {name: b, band_um: [0.5, 5.0]}]"])
    with pytest.raises(ConfigError, match=r"^cameras\.0\.band_um"):
        load_scenario(None, ["cameras=[{band_um: [8.0, 15.0]}]"])
    with pytest.raises(ConfigError, match=r"^cameras\.0: look_at_m must differ"):
        load_scenario(None, ["cameras=[{position_m: [0, 1, 0], look_at_m: [0, 1, 0]}]"])
    with pytest.raises(ConfigError, match=r"^cameras\.0\.frame_rate_hz: frame times"):
        schedule(load_scenario(None, ["cameras=[{frame_rate_hz: 30}]"]))
    assert main(["run", "--set", "cameras=[{focal_length_m: 0}]", "--no-progress"]) == 2
    assert "cameras.0.focal_length_m" in capsys.readouterr().err
    cloud = CloudState(pos=np.array([[0.0, 1.5, 0.0], [10.0, 20.0, 5.0]]), vel=np.zeros((2, 3)),
                       quat=np.tile([0.0, 0.0, 0.0, 1.0], (2, 1)), omega=np.zeros((2, 3)),
                       grounded=np.zeros(2, np.int32))
    inside = load_scenario(None, ["chaff.count=2", "cameras=[{position_m: [5, 10, 2], "
                                  "look_at_m: [5, 10, 0], resolution: [32, 32]}]"])
    with pytest.raises(ValueError, match=r"^cameras\.0\.position_m: the camera is inside the chaff"):
        render_frames(inside, cloud, 0.1)
    behind = load_scenario(None, ["chaff.count=2", "cameras=[{position_m: [0, 10, 50], "
                                  "look_at_m: [0, 10, 100], resolution: [32, 32]}]"])
    with pytest.raises(ValueError, match=r"^cameras\.0\.look_at_m: the chaff cloud is behind"):
        render_frames(behind, cloud, 0.1)
    with pytest.raises(ConfigError, match=r"^cameras\.1\.name: duplicate"):
        Renderer(load_scenario(None, ["cameras=[{name: a}, {name: a}]"]))
    with pytest.raises(ConfigError, match=r"^cameras\.0\.position_m: the camera is at or below"):
        Renderer(load_scenario(None, ["cameras=[{position_m: [0, -1, 500]}]"]))


def test_recovery_temperature_of_a_carrier_in_flight():
    from taichi_chaff.render.carrier import recovery_temperature

    # T (1 + Pr^(1/3) (gamma - 1)/2 M^2): 288.15 K at Mach 0.7, Pr 0.71: 313.3 K
    assert recovery_temperature(288.15, 0.7) == pytest.approx(313.3, abs=0.05)
    assert recovery_temperature(250.0, 0.0) == 250.0
