"""Host-side tests of the subject of tests/integration/test_footage_independent.py."""

from __future__ import annotations

import numpy as np
from footage_gen import foil_positions
from footage_independent_common import SCENE


def test_the_scene_has_the_carrier_pass_the_front():
    from footage_gen import carrier_x

    t = np.arange(0.0, SCENE.post_frames) / SCENE.fps
    ahead = np.array([carrier_x(SCENE, s) - foil_positions(SCENE, s)[:, 0].max() for s in t])
    assert ahead[5] < -1.0 and ahead[-10] > 5.0  # behind the front, then well past it
