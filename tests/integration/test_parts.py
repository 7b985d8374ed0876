"""``validate --parts`` (validation/parts.py): one foil's relaxation against Lin, Letchford &
Holmes's law within the stated factor (LIN_FACTOR), the law's own distances, and the
command's flags."""

import pytest

from taichi_chaff.validation.parts import (
    LIN_FACTOR,
    relaxation,
)


def test_aluminium_foil_relaxes_within_the_stated_factor_of_the_law():
    r = relaxation(2700.0, n=8, duration=0.1)
    assert r["K"] == pytest.approx(1.31e4, rel=0.01)
    for level, v in r["levels"].items():
        ratio = v["ours_median_m"] / v["law_m"]
        assert 1 / LIN_FACTOR <= ratio <= LIN_FACTOR, (level, ratio)
    assert r["levels"][0.9]["ours_median_m"] > r["levels"][0.5]["ours_median_m"]
