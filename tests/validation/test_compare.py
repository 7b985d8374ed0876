"""Long validation runs of the subject of tests/integration/test_compare.py."""

from __future__ import annotations

import pytest
from compare_common import check_round_trip

from taichi_chaff.driver.runner import run


@pytest.mark.slow
def test_round_trip_of_the_full_sled_scenario(tmp_path):
    run(None, out_dir=tmp_path / "run", plots=False)
    check_round_trip(tmp_path / "run", tmp_path)
