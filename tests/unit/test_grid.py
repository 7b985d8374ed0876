"""Host-side tests of the subject of tests/integration/test_grid.py."""

import pytest

pytestmark = pytest.mark.gpu  # on the --arch of the run


def test_table_size_must_be_a_power_of_two_of_at_least_64(bench):
    # The bucket of a cell is built from the low bits of its coordinates, so the
    # table is a power of two with at least 4 buckets along each axis (27 distinct
    # buckets around any cell); anything else is refused rather than mis-searched.
    from taichi_chaff.kernels.grid import HashGrid

    for bad in (1, 7, 32, 96):
        with pytest.raises(ValueError):
            HashGrid(8, bad)
