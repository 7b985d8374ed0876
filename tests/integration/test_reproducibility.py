"""Same seed, different CPU thread counts: bit-identical clouds.

Taichi fixes its thread count when it starts, once per process, so each run is a
separate interpreter; the runs go side by side."""

import numpy as np
from reproducibility_common import COMMON, assert_identical, run_at_threads

from helpers import ISOLATED


def test_one_and_two_threads_bit_identical(tmp_path):
    results = run_at_threads(tmp_path, [*ISOLATED, *COMMON])
    assert_identical(results)
    ref = results[1]
    assert np.ptp(ref["pos_2"][:, 2]) > 0.1  # the cloud has spread: a real run
    assert len([n for n in ref if n.startswith("pos_")]) == 3  # t = 0, 0.05, 0.1
