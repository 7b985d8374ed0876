"""What the intensity tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

from __future__ import annotations

import numpy as np

from taichi_chaff.render.renderer import Radiometry
from taichi_chaff.scenario.load import load_scenario

BAND = (3.7, 4.8)


EPSILON, T_K = 0.85, 900.0  # 900 K is a node of the BandRadiance table: exact to rounding


BURN = ("burn={ignition_delay_s: 0, ignition_delay_sd_s: 0, rise_s: 0, rise_sd_s: 0, "
        f"plateau_temperature_k: {T_K}, plateau_temperature_sd_k: 0, plateau_s: 100, "
        f"plateau_sd_s: 0, emissivity: {EPSILON}, emissivity_sd: 0}}")


# Neither sky nor ground nor path radiance: the excess is tau epsilon L.
BLACK = ["ground.enabled=false", "scene.sky={radiance_w_m2_sr: 0.0}", "scene.path_radiance=none",
         "scene.extinction_per_km=0.5", BURN]


PROBE = ("{name: probe, position_m: [0, 0, 0], look_at_m: [0, 0, 1], resolution: [64, 64], "
         "detector: {netd_k: 0}}")


FACE_ON = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # nd = +z, to the camera


def radiometry(n: int, *extra: str, camera: str = PROBE) -> Radiometry:
    return Radiometry(load_scenario(None, [f"chaff.count={n}", f"cameras=[{camera}]", *BLACK, *extra]))
