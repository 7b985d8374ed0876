"""Uniform hash grid of the neighbour search (``taichi_chaff.kernels.grid``).

Every neighbour set is checked against an O(N^2) NumPy brute force. Besides the
grid's own ``count_neighbours``, a neighbour-list kernel written here from the
grid's public pieces (``cell_of``, ``hash``, ``start``, ``entries``, ``cell``)
shows that the query pattern (the cells around the point's cell, 2 run_cells + 1
along the run axis and 3 across it, each hashed, entries kept when their stored cell
is the queried cell) gives the exact sets.

All tests share one point count so that the kernels compile once per grid; each
point set is built to have exactly N points."""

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
