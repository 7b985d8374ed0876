"""Uniform hash grid of the neighbour search (``taichi_chaff.kernels.grid``).

Every neighbour set is checked against an O(N^2) NumPy brute force. Besides the
grid's own ``count_neighbours``, a neighbour-list kernel written here from the
grid's public pieces (``cell_of``, ``hash``, ``start``, ``entries``, ``cell``)
shows that the query pattern (the cells around the point's cell, 2 run_cells + 1
along the run axis and 3 across it, each hashed, entries kept when their stored cell
is the queried cell) gives the exact sets.

All tests share one point count so that the kernels compile once per grid; each
point set is built to have exactly N points."""

import numpy as np
import pytest
import taichi as ti
from grid_common import LARGE_TABLE, MAXN, REFINED, SMALL_TABLE, N

pytestmark = pytest.mark.gpu  # on the --arch of the run


R_CHAFF = float(np.sqrt(0.025 * 0.030 / np.pi))  # 15.45 mm, default 25 x 30 mm foil


CUTOFF = 10.0 * R_CHAFF  # the interference cell size


@ti.kernel
def bucket_of_cells(grid: ti.template(), out: ti.template()):
    for i in out:
        out[i] = grid.hash(grid.cell[i])


def brute_sets(pts, radius):
    """Neighbours by definition: others with |x_k - x_i| < radius."""
    d = pts[:, None, :] - pts[None, :, :]
    near = (d * d).sum(-1) < radius * radius
    np.fill_diagonal(near, False)
    return [frozenset(np.flatnonzero(row).tolist()) for row in near]


def check_against_brute(bench, pts, cell, radius):
    """Both table sizes, and the refined grid, give exactly the brute-force sets, counts
    and id sums."""
    ref = brute_sets(pts, radius)
    ref_cnt = np.array([len(s) for s in ref])
    ref_ids = np.array([sum(s) for s in ref], dtype=np.int64)
    got = {}
    for table in (SMALL_TABLE, LARGE_TABLE, REFINED):
        cnt, ids, sets = bench.query(pts, cell, radius, table)
        bad = [i for i in range(N) if sets[i] != ref[i]]
        assert not bad, f"table {table}: neighbour list of point {bad[0]} differs ({len(bad)} points)"
        np.testing.assert_array_equal(cnt, ref_cnt, err_msg=f"count_neighbours, table {table}")
        np.testing.assert_array_equal(ids, ref_ids, err_msg=f"id sums, table {table}")
        got[table] = (cnt, ids, sets)
    # Collisions change nothing: small and large tables give identical answers.
    for other in (LARGE_TABLE, REFINED):
        small, large = got[SMALL_TABLE], got[other]
        assert np.array_equal(small[0], large[0]) and np.array_equal(small[1], large[1])
        assert small[2] == large[2]
    return ref_cnt


@pytest.mark.parametrize("seed, lo, hi, cell, radius_frac", [
    (1, -0.55, 0.50, CUTOFF, 1.0),  # straddles the origin, radius = cell
    (2, -0.55, 0.50, CUTOFF, 0.6),  # radius below the cell size
    (3, -3.10, -2.05, 0.2, 1.0),  # all coordinates negative
])
def test_random_cloud_matches_brute_force(bench, seed, lo, hi, cell, radius_frac):
    pts = np.random.default_rng(seed).uniform(lo, hi, (N, 3))
    cnt = check_against_brute(bench, pts, cell, radius_frac * cell)
    # Dense enough to mean something: N 4/3 pi r^3 / L^3 neighbours on average away
    # from the box faces (about 10 at r = 0.1545 m, L = 1.05 m); the faces cut that
    # by about a quarter, so ask for half of it.
    r = radius_frac * cell
    assert cnt.mean() > 0.5 * N * 4.0 / 3.0 * np.pi * r**3 / (hi - lo) ** 3
    assert cnt.max() < MAXN


def test_points_on_cell_faces(bench):
    # Lattice of spacing h/2 on [-2h, 2h]^3, h = 0.25 (binary-exact): every other
    # coordinate is an integer multiple of h, i.e. lies exactly on a cell face
    # (negative ones included, where floor and truncation differ). Radius 0.9 h
    # keeps the 26 lattice neighbours at h/2, h/sqrt2, h sqrt3/2 and excludes h.
    h = 0.25
    k = np.arange(-4, 5) * (h / 2)
    pts = np.stack(np.meshgrid(k, k, k, indexing="ij"), -1).reshape(-1, 3)
    cnt = check_against_brute(bench, pts, h, 0.9 * h)
    # Hand count: interior lattice points (7^3 of them) have all 26 neighbours.
    inner = np.all(np.abs(pts) < 2 * h - 1e-12, axis=1)
    assert inner.sum() == 343 and np.all(cnt[inner] == 26)
    # The corner (2h, 2h, 2h) has 7 (the other corners of its cube).
    corner = np.flatnonzero(np.all(pts == 2 * h, axis=1))[0]
    assert cnt[corner] == 7


def test_cloud_spanning_kilometres(bench):
    # 2 km box: 20 clusters of 36 points (Gaussian, sigma 0.1 m) plus 9 lone points;
    # cell indices reach about +-6500 and the neighbours sit inside clusters.
    rng = np.random.default_rng(4)
    centres = rng.uniform(-1000.0, 1000.0, (20, 3))
    pts = np.concatenate([(c + 0.1 * rng.standard_normal((36, 3))) for c in centres]
                         + [rng.uniform(-1000.0, 1000.0, (9, 3))])
    cnt = check_against_brute(bench, pts, CUTOFF, CUTOFF)
    assert cnt[:720].mean() > 3.0


def test_long_stack_gets_the_bits_along_it_and_stays_exact(bench):
    # The launch stack: a line along y, 729 points 3 mm apart and jittered by 1 mm,
    # 2.2 m long: 15 cells of 0.1545 m, with the 2 a query reaches beyond each end and one
    # more 20, 5 bits; across it 2 cells, 7, 3 bits. The small table (64 buckets) has no
    # bits to spare (2 each); the large one (15 bits) covers every need and spreads the
    # rest. The refined grid (y first, 5 cells per cutoff) needs 73 + 13 cells along y,
    # 7 bits, and 4 for its runs of 11 cells.
    rng = np.random.default_rng(9)
    pts = np.zeros((N, 3))
    pts[:, 1] = np.arange(N) * 3e-3
    pts += 1e-3 * rng.standard_normal((N, 3))
    cnt = check_against_brute(bench, pts, CUTOFF, CUTOFF)
    assert cnt.mean() > 90
    assert tuple(bench.grids[SMALL_TABLE].axis_bits[None]) == (2, 2, 2)
    assert tuple(bench.grids[LARGE_TABLE].axis_bits[None]) == (5, 5, 5)
    assert bench.grids[REFINED].run_axis[None] == 1  # axes (y, x, z)
    assert tuple(bench.grids[REFINED].axis_bits[None]) == (7, 4, 4)
    # 60 m long (the 1e5-foil stack is 20 m): 389 cells + 5 need 9 bits along y, which
    # come first; the default split (5, 5, 5) would fold the stack 12 times onto itself.
    # Refined, 1942 + 13 cells need 11 bits, and the table has 15.
    pts[:, 1] *= 60.0 / pts[:, 1].max()
    check_against_brute(bench, pts, CUTOFF, CUTOFF)
    assert tuple(bench.grids[LARGE_TABLE].axis_bits[None]) == (3, 9, 3)
    assert tuple(bench.grids[REFINED].axis_bits[None]) == (11, 2, 2)


def test_far_clumps_do_not_fold_onto_each_other(bench):
    # Two clumps of 3 x 3 x 3 cells, 2^20 cells apart along y: the table (15 bits) has
    # no room for that range, and keeping only the low bits of the coordinates would
    # put both in the same buckets, every entry beside those of the other clump. The
    # hash of the dropped bits (``HashGrid.hash``) sends the far clump elsewhere.
    rng = np.random.default_rng(21)
    pts = CUTOFF * rng.uniform(0.0, 3.0, (N, 3))
    pts[N // 2:, 1] += CUTOFF * 2**20
    check_against_brute(bench, pts, CUTOFF, CUTOFF)
    grid = bench.grids[LARGE_TABLE]
    assert grid.axis_bits[None][1] > 2  # bits across the run axis to hash into
    bucket, cell = grid.bucket.to_numpy(), grid.cell.to_numpy()
    clump = np.arange(N) >= N // 2
    assert len(set(bucket[clump]) & set(bucket[~clump])) == 0
    assert len({tuple(c) for c in cell}) == 54  # each clump in its 27 cells


def test_all_points_in_one_cell(bench):
    # 100 points in the single cell (-1, 2, -5) (coordinates in [c h, (c+1) h)),
    # the other 629 spread 3 m apart far away (no neighbours, but sharing buckets).
    h = CUTOFF
    rng = np.random.default_rng(5)
    cell = np.array([-1, 2, -5])
    inside = (cell + rng.uniform(0.02, 0.98, (100, 3))) * h
    far = np.stack([500.0 + 3.0 * np.arange(629), np.full(629, -40.0), np.full(629, 7.0)], -1)
    pts = np.concatenate([inside, far])
    cnt = check_against_brute(bench, pts, h, h)
    assert np.all(cnt[100:] == 0) and cnt[:100].min() > 30
    grid = bench.grids[SMALL_TABLE]
    bench.pos.from_numpy(pts)
    grid.build(bench.pos, h)
    np.testing.assert_array_equal(grid.cell.to_numpy()[:100], np.tile(cell, (100, 1)))


@pytest.mark.parametrize("table", [SMALL_TABLE, LARGE_TABLE, REFINED])
@pytest.mark.parametrize("cloud", ["random", "one_cell", "lattice"])
def test_layout_is_a_permutation_sorted_by_id_in_each_bucket(bench, table, cloud):
    rng = np.random.default_rng(6)
    if cloud == "random":
        pts, h = rng.uniform(-1.0, 1.0, (N, 3)), CUTOFF
    elif cloud == "one_cell":
        pts, h = rng.uniform(0.1, 0.2, (N, 3)), 0.25  # all in cell (0, 0, 0)
    else:
        k = np.arange(-4, 5) * 0.125
        pts, h = np.stack(np.meshgrid(k, k, k, indexing="ij"), -1).reshape(-1, 3), 0.25
    grid = bench.grids[table]
    bench.pos.from_numpy(pts)
    grid.build(bench.pos, h)
    entries, start, cells = grid.entries.to_numpy(), grid.start.to_numpy(), grid.cell.to_numpy()
    # Stored cell = floor(x / h) in the grid's axis order, run_cells times finer along the
    # run axis (h = 0.25 is binary-exact; for h = CUTOFF the random points are nowhere
    # near a face at the ulp level).
    run, run_cells = grid.run_axis[None], grid.run_cells[None]
    axes = [run] + [a for a in range(3) if a != run]
    scale = np.array([run_cells, 1, 1]) / h
    np.testing.assert_array_equal(cells, np.floor(pts[:, axes] * scale).astype(np.int64))
    assert sorted(entries.tolist()) == list(range(N))  # a permutation of the ids
    size = grid.table_size
    assert start[0] == 0 and start[size] == N and np.all(np.diff(start) >= 0)
    bucket_of_cells(grid, bench.bucket)
    bucket = bench.bucket.to_numpy()
    assert bucket.min() >= 0 and bucket.max() < size
    for b in np.flatnonzero(np.diff(start)):
        ids = entries[start[b]:start[b + 1]]
        assert np.all(np.diff(ids) > 0), f"bucket {b} not sorted by id"
        assert np.all(bucket[ids] == b), f"bucket {b} holds ids of another bucket"


def test_bench_points_hold_about_20_neighbours_and_match_brute_force(bench):
    """The benchmark's box gives the ~20 neighbours within the cutoff that the issue
    specifies (20 in the bulk, fewer near the faces: 18.3 at N = 1e4), and its grid pass
    counts exactly what its brute-force pass counts."""
    from taichi_chaff.bench.grid import random_points, time_taichi

    row = time_taichi(random_points(4000), brute=True)
    assert row["counts_match_brute"]
    assert 15.0 < row["mean_neighbours"] < 20.0


def test_serial_and_parallel_builds_give_the_same_layout(bench):
    """The build's layout does not depend on how its loops run (serial on the CPU,
    parallel on the GPUs): same entries, starts, cells and gathered positions."""
    from taichi_chaff.kernels.grid import HashGrid

    pts = np.random.default_rng(8).uniform(-0.6, 0.6, (N, 3))
    bench.pos.from_numpy(pts)
    layouts = []
    for serial in (True, False):
        grid = HashGrid(N, LARGE_TABLE, serial=serial)
        grid.build(bench.pos, CUTOFF)
        layouts.append([getattr(grid, k).to_numpy() for k in
                        ("entries", "start", "cell", "sorted_pos")])
    for a, b in zip(*layouts):
        np.testing.assert_array_equal(a, b)
