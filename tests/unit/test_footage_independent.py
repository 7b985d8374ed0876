"""compare held to footage it did not draw (``footage_gen``: NumPy and OpenCV only): a
carrier slower than the cloud's front at first that then passes it and leaves the cloud
behind, in 16-bit PNG, FFV1 and 8-bit forms."""

from __future__ import annotations

import numpy as np
from footage_gen import foil_positions
from footage_independent_common import SCENE


def test_the_scene_has_the_carrier_pass_the_front():
    from footage_gen import carrier_x

    t = np.arange(0.0, SCENE.post_frames) / SCENE.fps
    ahead = np.array([carrier_x(SCENE, s) - foil_positions(SCENE, s)[:, 0].max() for s in t])
    assert ahead[5] < -1.0 and ahead[-10] > 5.0  # behind the front, then well past it
