"""Long validation runs of the subject of tests/integration/test_predict.py."""

import numpy as np
import pytest
from predict_common import IMAGED, TINY

from taichi_chaff.ensembles.calibrate import Measured
from taichi_chaff.ensembles.predict import predict


@pytest.mark.slow
def test_image_bands_repeat_bit_for_bit_on_a_local_cluster(imaged, tmp_path):
    again = predict(IMAGED, members=3, out=tmp_path / "again", workers=2, progress=False, images=True)
    assert (again.out / "bands.csv").read_bytes() == (imaged.out / "bands.csv").read_bytes()


@pytest.mark.slow
def test_band_covers_a_synthetic_truth_about_90_percent(tmp_path):
    """Truths: the members of a second ensemble (another master seed), i.e. draws from the
    same uncertainty model. Over 24 truths x 2 times x 3 extents the 5-95 % band of 48
    members should hold about 88 % (a band of empirical quantiles from n = 48 covers a new
    draw with probability about 0.9 (n - 1) / (n + 1)); times and extents of one truth are
    correlated, so the tolerance is wide: 0.75 to 0.97."""
    pred = predict(TINY, members=48, workers=0, progress=False)
    truth = predict({**TINY, "seed": 2}, members=24, workers=0, progress=False)
    later = truth.t > 0
    inside = [pred.compare(Measured(truth.t[later], {c: truth.values[c][i, later]
                                                      for c in ("x_len", "y_len", "z_len")})).coverage
              for i in range(len(truth.seeds))]
    assert 0.75 <= np.mean(inside) <= 0.97
