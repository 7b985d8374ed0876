"""What the grid tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

import pytest
import taichi as ti

from taichi_chaff import runtime

N = 729  # = 9^3, the face lattice below


MAXN = 128  # neighbour-list capacity per point


SMALL_TABLE = 64  # smallest table the grid accepts: heavy bucket sharing


LARGE_TABLE = 1 << 15


REFINED = "refined"  # the large table, y first with run_cells = 5


@ti.kernel
def neighbour_lists(grid: ti.template(), pos: ti.template(), inv_cell: float, radius: float,
                    out: ti.template(), nout: ti.template()):
    """Full neighbour list of every point (ids, unordered) and its length."""
    r2 = radius * radius
    run = grid.run_cells[None]
    for i in pos:
        ci = grid.cell_of(pos[i], inv_cell)
        m = 0
        for dx, dy, dz in ti.ndrange((-run, run + 1), (-1, 2), (-1, 2)):
            c = ci + ti.Vector([dx, dy, dz])
            b = grid.hash(c)
            for e in range(grid.start[b], grid.start[b + 1]):
                k = grid.entries[e]
                if k != i and (grid.cell[k] == c).all() and (pos[k] - pos[i]).norm_sqr() < r2:
                    if m < ti.static(MAXN):
                        out[i, m] = k
                    m += 1
        nout[i] = m


class Bench:
    """Fields shared by the tests of this module (allocated once)."""

    def __init__(self, arch):
        from taichi_chaff.kernels.grid import HashGrid

        runtime.init(arch, "f64", None)  # again: an earlier f32 test may have restarted Taichi
        self.pos = ti.Vector.field(3, ti.f64, shape=N)
        self.cnt = ti.field(ti.i32, shape=N)
        self.ids = ti.field(ti.i64, shape=N)
        self.lists = ti.field(ti.i32, shape=(N, MAXN))
        self.nlist = ti.field(ti.i32, shape=N)
        self.bucket = ti.field(ti.i32, shape=N)
        # Both build paths: serial (the CPU default) and parallel (the GPU default); and
        # the interference grid's: y first, its cells 5 times finer (2 R).
        self.grids = {SMALL_TABLE: HashGrid(N, SMALL_TABLE, serial=True),
                      LARGE_TABLE: HashGrid(N, LARGE_TABLE, serial=False),
                      REFINED: HashGrid(N, LARGE_TABLE, serial=True)}
        assert self.grids[REFINED].set_run_axis(1, 5) == 5

    def query(self, pts, cell, radius, table):
        """Build the grid of ``table`` buckets on pts; (count, idsum, list sets)."""
        assert pts.shape == (N, 3)
        grid = self.grids[table]
        self.pos.from_numpy(pts)
        grid.build(self.pos, cell)
        grid.count_neighbours(1.0 / cell, radius, self.cnt, self.ids)
        neighbour_lists(grid, self.pos, 1.0 / cell, radius, self.lists, self.nlist)
        nl = self.nlist.to_numpy()
        assert nl.max() <= MAXN, "neighbour buffer too small for this test cloud"
        lists = self.lists.to_numpy()
        sets = [frozenset(lists[i, :nl[i]].tolist()) for i in range(N)]
        assert all(len(s) == n for s, n in zip(sets, nl)), "a neighbour listed twice"
        return self.cnt.to_numpy(), self.ids.to_numpy(), sets


@pytest.fixture(scope="module")
def bench(ti_arch):
    return Bench(ti_arch)
