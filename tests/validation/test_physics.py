"""Long validation runs of the subject of tests/integration/test_physics.py."""

import numpy as np
import pytest
from physics_common import AIRCRAFT, check_mirror, mirror_pair

from taichi_chaff.driver.runner import run

from helpers import NO_CAMERAS


@pytest.mark.slow
def test_mirror_symmetry_with_interference():
    check_mirror(*mirror_pair(), tol=1e-8)


@pytest.mark.slow
@pytest.mark.parametrize("source", [None, AIRCRAFT], ids=["sled", "aircraft"])
def test_shipped_extents_match_a_fine_reference(source):
    """The shipped scenarios (1000 chaffs, interference on, to 2 s) at the default
    tolerance against steps of at most dt_s / 8 (rtol 1e-6: the same refresh schedule,
    the integration converged): the largest 1-99 % span difference over the axes, at
    every output time, stays under 3 % and averages under 1 %. Measured: worst 2.8 %
    (sled, 0.05 s) and 1.5 % (aircraft, 0.1 s), mean 0.87 % and 0.46 %; the scheme
    before (fixed 5e-5 s, first order) gave 7.9 % and 6.4 %, mean 1.7 % and 1.5 %. The
    spans cannot agree to 1 % at every time: moving the sled's launch positions by 1 nm
    moves them by 2 % at 0.05 s (docs/model.md, "Time stepping")."""
    common = [*NO_CAMERAS, "time.output_interval_s=0.05"]
    got = run(source, overrides=common, plots=False)
    ref = run(source, overrides=[*common, "time.rtol=1e-6", "time.dt_max_s=6.25e-6"], plots=False)
    worst = np.max([np.abs(got.extents[c][1:] / ref.extents[c][1:] - 1.0)
                    for c in ("x_span_1_99", "y_span_1_99", "z_span_1_99")], axis=0)
    assert worst.max() < 0.03 and worst.mean() < 0.01, (worst.max(), worst.mean())
