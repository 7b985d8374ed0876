"""Long validation runs of the subject of tests/integration/test_reproducibility.py."""

import pytest
from reproducibility_common import COMMON, assert_identical, run_at_threads


@pytest.mark.slow
def test_one_and_two_threads_bit_identical_with_interference(tmp_path):
    assert_identical(run_at_threads(tmp_path, COMMON, timeout=900))
