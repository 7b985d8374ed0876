"""Same seed, different CPU thread counts: bit-identical clouds.

Taichi fixes its thread count when it starts, once per process, so each run is a
separate interpreter; the runs go side by side."""

import pytest
from reproducibility_common import COMMON, assert_identical, run_at_threads


@pytest.mark.slow
def test_one_and_two_threads_bit_identical_with_interference(tmp_path):
    assert_identical(run_at_threads(tmp_path, COMMON, timeout=900))
