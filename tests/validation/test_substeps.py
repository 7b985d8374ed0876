"""The rotation sub-steps of the shipped sled scenario (docs/model.md, "Time stepping"):
1, 2 and 4 sub-steps give the extents of 8 within 3 %, so that the default single
sub-step is enough (slow: four 2 s runs of 1000 chaffs with interference)."""

import numpy as np
import pytest

from taichi_chaff import run

TIMES = (0.05, 0.2, 0.5, 1.0, 2.0)


COLUMNS = ("x_span_1_99", "y_span_1_99", "z_span_1_99", "x_len", "z_len")


# sub-steps -> the largest relative difference from 8 sub-steps over TIMES and COLUMNS
BOUNDS = {1: 0.03, 2: 0.03, 4: 0.03}


def _extents(substeps: int) -> np.ndarray:
    res = run(None, overrides=[f"rotation.substeps={substeps}", "cameras=[]", "output.snapshots=false"],
              plots=False)
    return np.array([[res.at(t)[c] for c in COLUMNS] for t in TIMES])


@pytest.mark.slow
def test_substeps_change_the_shipped_extents_by_under_3_percent():
    fine = _extents(8)
    worst = {n: float(np.max(np.abs(_extents(n) / fine - 1.0))) for n in BOUNDS}
    assert all(worst[n] < BOUNDS[n] for n in BOUNDS), worst
