"""Uniform grid hash for neighbour queries, rebuilt every step.

Cell = floor(x / cell_size) (never truncation, which misfiles negative
coordinates), in the grid's axis order: the run axis first, whose cells are
``run_cells`` times finer, so that a query reads along it no further than it needs
(``set_run_axis``; the interference grid's run axis is that of the launch stack, a line
of foils: its cells across the line cost nothing). Cells are folded into a fixed table
of 2^bits buckets by keeping the low bits of each cell coordinate, the run axis in the
lowest, so any cloud extent fits and a run of cells along it within a block of 2^bits
cells is one contiguous span of entries. How many of the bits go to each axis is chosen
at each build from the range of occupied cells along it (``layout``), so that a long
stack is not folded onto itself while the table has bits to spare; where the cloud is
wider than that, a hash of the dropped high bits scatters the far cells (``hash``),
which a regular folding would stack onto the dense ones. With at least 2 run_cells + 1
buckets along the run axis and 4 along the others, the cells a query visits (2
run_cells + 1 along the run axis, 3 across it) fall in distinct buckets, and a point
within the cutoff always lies in one of them, so a distance test alone is exact:
entries of far cells that share a bucket fail it. Build: cells and their range,
layout, count per bucket, serial prefix sum, scatter, each bucket sorted by point id
(so the layout, and everything read from it, is deterministic), then positions are
gathered in that order so that a query reads contiguous memory.
"""

import taichi as ti


def table_bits(table_size: int) -> int:
    """Bits of a power-of-two table of at least 64 buckets (4 along each axis)."""
    bits = table_size.bit_length() - 1
    if 1 << bits != table_size or bits < 6:
        raise ValueError(f"table_size must be a power of two >= 64, got {table_size}")
    return bits


def run_bits(run_cells: int) -> int:
    """Bits along the run axis that keep a query's 2 run_cells + 1 cells in distinct buckets."""
    return max(2, (2 * run_cells).bit_length())


@ti.func
def mix3(a, b, c):
    """A 32-bit hash of three integers: each times an odd constant, summed, then the
    finaliser of MurmurHash3 (fmix32, Appleby 2011) so that every output bit depends on
    every input bit."""
    x = (ti.cast(a, ti.u32) * ti.u32(0x9E3779B1) + ti.cast(b, ti.u32) * ti.u32(0x85EBCA77)
         + ti.cast(c, ti.u32) * ti.u32(0xC2B2AE3D))
    x ^= x >> 16
    x *= ti.u32(0x85EBCA6B)
    x ^= x >> 13
    x *= ti.u32(0xC2B2AE35)
    x ^= x >> 16
    return ti.cast(x, ti.i32)


@ti.data_oriented
class HashGrid:
    """``serial``: run the build's loops serially; default on the CPU backends, where a
    parallel loop's dispatch and contended atomics cost more than they save
    (docs/performance.md, "Neighbour search"). The layout is the same either way."""

    def __init__(self, n: int, table_size: int, dtype=float, serial: bool | None = None,
                 capacity: int | None = None, table_capacity: int | None = None):
        table_bits(table_size)
        if serial is None:
            serial = ti.lang.impl.current_cfg().arch in (ti.x64, ti.arm64)
        self.serial = serial
        # The fields hold up to ``capacity`` points and ``table_capacity`` buckets; the
        # loops run over the ``live`` points and the ``buckets`` in use (``resize``)
        capacity, table_capacity = capacity or n, table_capacity or table_size
        self.live = ti.field(ti.i32, shape=())
        self.buckets = ti.field(ti.i32, shape=())
        self.table_bits = ti.field(ti.i32, shape=())
        self.run_axis = ti.field(ti.i32, shape=())  # 0, 1, 2: the other two follow in order
        self.run_cells = ti.field(ti.i32, shape=())  # cells per cell size along the run axis
        self.axis_bits = ti.Vector.field(3, ti.i32, shape=())  # the table's bits per axis
        self.cell_lo = ti.Vector.field(3, ti.i32, shape=())  # range of the occupied cells
        self.cell_hi = ti.Vector.field(3, ti.i32, shape=())
        self.cell = ti.Vector.field(3, ti.i32, shape=capacity)  # cell of each point, by id
        self.bucket = ti.field(ti.i32, shape=capacity)
        self.count = ti.field(ti.i32, shape=table_capacity)
        self.start = ti.field(ti.i32, shape=table_capacity + 1)
        self.entries = ti.field(ti.i32, shape=capacity)  # point ids, by bucket then id
        # In entry order; SoA, so that the distance tests of a span read three
        # contiguous arrays (faster than AoS at every N on the CPU).
        self.sorted_pos = ti.Vector.field(3, dtype, shape=capacity, layout=ti.Layout.SOA)
        self.resize(n, table_size)
        self.set_run_axis(0, 1)

    def resize(self, n: int, table_size: int) -> None:
        """Hold the first n points in a table of ``table_size`` buckets, within the fields'
        capacity, from the next build on."""
        bits = table_bits(table_size)
        if n > self.entries.shape[0] or table_size > self.count.shape[0]:
            raise ValueError(f"{n} points in {table_size} buckets exceed the grid's fields")
        self.n, self.table_size, self.bits = n, table_size, bits
        self.live[None], self.buckets[None], self.table_bits[None] = n, table_size, bits

    def fit_run_cells(self, run_cells: int) -> int:
        """``run_cells``, or as many as the table has bits for (4 buckets along each other
        axis)."""
        k = max(1, run_cells)
        while k > 1 and run_bits(k) + 4 > self.bits:
            k -= 1
        return k

    def set_run_axis(self, axis: int, run_cells: int) -> int:
        """The run axis (0, 1, 2 for x, y, z; the other two follow in their order) and its
        cells per cell size (``fit_run_cells``), for the builds from now on. Returns the
        number of cells set."""
        k = self.fit_run_cells(run_cells)
        self.run_axis[None], self.run_cells[None] = axis, k
        return k

    @ti.func
    def hash(self, c):
        """Bucket of a cell: the low bits of each coordinate (two's complement), as many
        along each axis as the last build's ``layout`` chose, with the bits across the
        run axis above their lowest two flipped by a hash of the bits that folding drops
        (c >> bits). A cloud wider than the table then spreads over it instead of
        folding a dense region onto itself. The lowest two bits across the run axis and
        the run axis's own bits are untouched, so the cells a query visits stay in
        distinct buckets and a run within one block of 2^bits cells along the run axis
        stays one span."""
        b = self.axis_bits[None]
        low = ((c[0] & ((1 << b[0]) - 1)) | ((c[1] & ((1 << b[1]) - 1)) << b[0])
               | ((c[2] & ((1 << b[2]) - 1)) << (b[0] + b[1])))
        mask = ((((1 << (b[1] - 2)) - 1) << (b[0] + 2))
                | (((1 << (b[2] - 2)) - 1) << (b[0] + b[1] + 2)))
        return low ^ (mix3(c[0] >> b[0], c[1] >> b[1], c[2] >> b[2]) & mask)

    @ti.func
    def layout(self):
        """Bits per axis, from the range of the occupied cells: the run axis gets the bits
        that a query's run needs and the others 2 each (4 buckets), then one bit at a time
        goes to the axis whose occupied cells, with the cells a query reaches beyond them
        and one more on each side, are the furthest from fitting unfolded; once all fit,
        to the axis with the fewest bits (the run axis first). Deterministic: it depends on
        the cell range only."""
        k = self.run_cells[None]
        need = ti.Vector([0, 0, 0])
        for a in ti.static(range(3)):
            reach = k if a == 0 else 1
            width = self.cell_hi[None][a] - self.cell_lo[None][a] + 3 + 2 * reach
            while need[a] < 30 and (1 << need[a]) < width:
                need[a] += 1
        bits = ti.Vector([2, 2, 2])
        while (1 << bits[0]) < 2 * k + 1:
            bits[0] += 1
        for _ in range(self.table_bits[None] - bits.sum()):
            a, lack = 0, need[0] - bits[0]
            for d in ti.static(range(1, 3)):
                if need[d] - bits[d] > lack:
                    a, lack = d, need[d] - bits[d]
            if lack <= 0:
                a = 0
                for d in ti.static(range(1, 3)):
                    if bits[d] < bits[a]:
                        a = d
            bits[a] += 1
        self.axis_bits[None] = bits

    @ti.func
    def cell_of(self, x, inv_cell):
        """The cell of the point x, in the grid's axis order: the run axis, then the other
        two in their order (``set_run_axis``)."""
        a = self.run_axis[None]
        xa = ti.Vector([ti.select(a == 0, x[0], ti.select(a == 1, x[1], x[2])),
                        ti.select(a == 0, x[1], x[0]), ti.select(a == 2, x[1], x[2])])
        xa[0] *= self.run_cells[None]
        return ti.cast(ti.floor(xa * inv_cell), ti.i32)

    @ti.func
    def run_spans(self, c, nx):
        """Number of entry spans holding the run of cells c + (0..nx-1, 0, 0) along the run
        axis, nx <= 2 run_cells + 1 <= 2^bits along it: one within a block of 2^bits cells,
        two when the run crosses into the next block (``hash``)."""
        b0 = self.axis_bits[None][0]
        return 1 + ti.select((c[0] & ((1 << b0) - 1)) + nx > (1 << b0), 1, 0)

    @ti.func
    def run_span(self, c, nx, sp, nspans):
        """Entry range [lo, hi) of span ``sp`` of the run of nx cells from cell c: the
        run's cells up to the block's end, then those beyond it."""
        b0 = self.axis_bits[None][0]
        first = ti.select(nspans == 1, nx, (1 << b0) - (c[0] & ((1 << b0) - 1)))
        skip = ti.select(sp == 0, 0, first)
        b = self.hash(c + ti.Vector([skip, 0, 0]))
        return self.start[b], self.start[b + ti.select(sp == 0, first, nx - first)]

    @ti.func
    def fill(self, pos: ti.template(), inv_cell):
        """The build's loops, one after another: cells and their range, layout, count,
        prefix sum, scatter, sort. Called at the top level of a kernel (``_build``, or
        one that goes on to query the grid)."""
        self.cell_lo[None] = ti.Vector([2**31 - 1] * 3)
        self.cell_hi[None] = ti.Vector([-(2**31)] * 3)
        ti.loop_config(serialize=ti.static(self.serial))
        for i in range(self.live[None]):
            c = self.cell_of(pos[i], inv_cell)
            self.cell[i] = c
            for a in ti.static(range(3)):
                ti.atomic_min(self.cell_lo[None][a], c[a])
                ti.atomic_max(self.cell_hi[None][a], c[a])
        ti.loop_config(serialize=True)
        for _ in range(1):
            self.layout()
        ti.loop_config(serialize=ti.static(self.serial))
        for b in range(self.buckets[None]):
            self.count[b] = 0
        ti.loop_config(serialize=ti.static(self.serial))
        for i in range(self.live[None]):
            b = self.hash(self.cell[i])
            self.bucket[i] = b
            ti.atomic_add(self.count[b], 1)
        ti.loop_config(serialize=True)
        for b in range(self.buckets[None]):
            self.start[b + 1] = self.start[b] + self.count[b]
        ti.loop_config(serialize=ti.static(self.serial))
        for b in range(self.buckets[None]):
            self.count[b] = 0
        ti.loop_config(serialize=ti.static(self.serial))
        for i in range(self.live[None]):
            b = self.bucket[i]
            slot = ti.atomic_add(self.count[b], 1)
            self.entries[self.start[b] + slot] = i
        ti.loop_config(serialize=ti.static(self.serial))
        for b in range(self.buckets[None]):
            lo, hi = self.start[b], self.start[b + 1]
            for e in range(lo + 1, hi):  # insertion sort by id: buckets are short
                key = self.entries[e]
                j = e - 1
                while j >= lo and self.entries[j] > key:
                    self.entries[j + 1] = self.entries[j]
                    j -= 1
                self.entries[j + 1] = key
            for e in range(lo, hi):
                self.sorted_pos[e] = pos[self.entries[e]]

    @ti.kernel
    def _build(self, pos: ti.template(), inv_cell: float):
        self.fill(pos, inv_cell)

    def build(self, pos, cell_size: float) -> None:
        self._build(pos, 1.0 / cell_size)

    @ti.kernel
    def count_neighbours(self, inv_cell: float, radius: float, out_count: ti.template(),
                         out_idsum: ti.template()):
        """Per point: number of others within ``radius`` (<= cell size) and the sum
        of their ids. The query pattern every stage uses: points in entry order,
        the 9 rows of 2 run_cells + 1 cells around each (``run_spans``), a distance test
        per entry."""
        r2 = radius * radius
        k = self.run_cells[None]
        for e in range(self.live[None]):
            x = self.sorted_pos[e]
            ce = self.cell[self.entries[e]]
            cnt = 0
            ids = ti.i64(0)
            for dy, dz in ti.ndrange((-1, 2), (-1, 2)):
                c0 = ce + ti.Vector([-k, dy, dz])
                ns = self.run_spans(c0, 2 * k + 1)
                for sp in range(ns):
                    lo, hi = self.run_span(c0, 2 * k + 1, sp, ns)
                    for f in range(lo, hi):  # branch-free: the test is unpredictable
                        hit = ((self.sorted_pos[f] - x).norm_sqr() < r2) & (f != e)
                        cnt += ti.select(hit, 1, 0)
                        ids += ti.select(hit, self.entries[f], 0)
            i = self.entries[e]
            out_count[i] = cnt
            out_idsum[i] = ids
