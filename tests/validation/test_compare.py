"""`taichi-chaff compare`: extents recovered from degraded synthetic footage (a dense
cloud, a sparse scatter of point-like foils, 8- and 16-bit videos), the round trip
through the project's own sled imagers, a run compared with its own rendering, and
every bad input an exit-2 one-liner."""

from __future__ import annotations

import pytest
from compare_common import check_round_trip

from taichi_chaff.driver.runner import run


@pytest.mark.slow
def test_round_trip_of_the_full_sled_scenario(tmp_path):
    run(None, out_dir=tmp_path / "run", plots=False)
    check_round_trip(tmp_path / "run", tmp_path)
