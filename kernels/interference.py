"""Aerodynamic interference factors a_x', a_y' of sec. 3.2 (eqs. 33-41) on the grid.

For chaff j, every chaff k in front of it (``(x_k - x_j) . nv_j > 0``) within the
cutoff contributes ``c = a_l(r) * s / s_ref``: eq. (40) distance factor times the
overlap area of eqs. (33)-(39), entering as ``a_x' = 1 - a_l s / (pi R^2)``
(docs/model.md, "Interference").
Contributions are combined by the scenario's rule; ``a_y' = k a_x'`` (eq. 41).
"""

import taichi as ti

from taichi_chaff.kernels.rigid import TINY
from taichi_chaff.kernels.trig import acos_unit

BRANCH_SMOOTH, BRANCH_PRINTED = 0, 1
COMBINE_STRONGEST, COMBINE_SUM, COMBINE_PRODUCT = 0, 1, 2
BATCH = 32  # entries that passed the cheap tests, evaluated together
# A lead wake's c, evaluated outside the scan, may differ from the scan's value by
# rounding: it is trusted only this far from a decision (1e-4 covers f32's few ulp)
LEAD_MARGIN = 1e-4
# Candidates per chaff that switch the grid to the stack's layout, and back (the stack's
# cells pay where the scan costs, and cost rows where the cloud is sparse:
# docs/performance.md, "Along the stack: the grid's run axis")
DENSE_FROM, DENSE_UNTIL = 64, 16
# Under ``product``, the scan reads the wakes nearer than NEAR_RADII R first, NEAR_BATCH at
# a time, and the rest only if those leave a factor above 0: the near wakes are the
# strong ones, and a few of them end most scans (docs/performance.md, "Near wakes first")
WINDOW_ALL, WINDOW_NEAR, WINDOW_FAR = 0, 1, 2
NEAR_RADII, NEAR_BATCH = 0.5, 8


@ti.func
def distance_factor(q, q_cut, branch: ti.template()):
    """a_l of eq. (40) at q = r/R: first branch for q <= 1; beyond, the printed
    quadratic or the smooth replacement a_l(1) (1 - (q-1)/(q_cut-1))^2
    (docs/model.md, "Interference")."""
    first = ((((-1.413 * q) + 2.968) * q - 1.922) * q + 0.489) * q + 1.056
    out = 0.0
    if q <= 1.0:
        out = first
    elif q < q_cut:
        if ti.static(branch == BRANCH_PRINTED):
            out = (-0.889 * q + 0.896) * q + 0.952
        else:
            u = 1.0 - (q - 1.0) / (q_cut - 1.0)
            out = 1.178 * u * u  # 1.178 = first branch at q = 1
    return out


@ti.func
def overlap_area(d, nv, nd_k, radius, a_j, w_j):
    """Overlap area s of eqs. (33)-(39) for k at offset d from j, flight along nv; a_j =
    nd_j . nv and w_j = nd_j x nv are j's, the same for every k.

    With t = nv x d = |x_k - x_0| m (eq. 39) and m = nv x n, unit, eq. (34)'s radius along
    n is R sqrt((nd . nv)^2 + (nd . m)^2) (the axis nd x nv has |.|^2 = 1 - (nd . nv)^2
    and (nd x nv) . n = nd . m), the tilt of eq. (38) is |nd_k . m|, and nd_j . t =
    d . w_j. When the centre line is parallel to nv, n is taken in the plane of nv and
    nd_j and lambda = 1: the limit that reproduces Table 3 (docs/model.md, "Checks
    against Tables 2 and 3")."""
    t = nv.cross(d)
    rp = t.norm()  # |x_k - x_0| of eq. (33)
    offset = rp > 1e-9 * radius  # else k is on j's flight line
    b_j, b_k, lam = 0.0, 0.0, 1.0  # nd_j . m, nd_k . m, eq. (38)
    if offset:
        inv = 1.0 / rp
        b_j, b_k = d.dot(w_j) * inv, nd_k.dot(t) * inv
    else:
        m = ti.Vector([0.0, 0.0, 0.0])
        if w_j.norm() > TINY:  # n along nd_j's part across nv: m along nv x nd_j
            m = -w_j / w_j.norm()
        else:  # nd_j along nv: the projected disc is a circle, any n will do
            n = ti.Vector([1.0, 0.0, 0.0]) - nv[0] * nv
            if n.norm() < 0.5:
                n = ti.Vector([0.0, 1.0, 0.0]) - nv[1] * nv
            m = nv.cross(n / n.norm())
        b_k = nd_k.dot(m)  # b_j = 0: m is across nd_j
    a_k = nd_k.dot(nv)
    r_j = radius * ti.sqrt(a_j * a_j + b_j * b_j)  # eq. (34)
    r_k = radius * ti.sqrt(a_k * a_k + b_k * b_k)
    l = r_k - rp + r_j  # eq. (35)
    s = 0.0
    if l > 0.0:
        if offset:
            st = ti.min(ti.abs(b_k), 1.0)
            lam = ti.sqrt(1.0 - st * st)  # eq. (38): cos(arcsin(.))
        s = ti.math.pi * radius * radius
        if r_j > TINY:
            l2 = 0.5 * l * radius / r_j  # eq. (36), l'' = l'/2
            if l2 < radius:
                s = 2.0 * (radius * radius * acos_unit((radius - l2) / radius)
                           - ti.sqrt(2.0 * radius * l2 - l2 * l2) * (radius - l2))  # eq. (37)
        s *= lam
    return s


@ti.data_oriented
class InterferenceStage:
    """The interference factors of the chaffs of ``chaff`` (kernels.dynamics.ChaffFields),
    found on ``grid`` (cell = cutoff), alone (``refresh``) or with the step after them in
    one launch (``refresh_step``). The parameters are a 0-d struct field written once
    (``params``): an argument is packed anew at every launch (docs/performance.md,
    "Kernel launches")."""

    def __init__(self, rt, chaff, grid):
        self.chaff, self.grid = chaff, grid
        self.Params = ti.types.struct(radius=rt.float, cutoff=rt.float, s_ref=rt.float,
                                      k_lift=rt.float, min_factor=rt.float, zero_below=rt.float)
        self.params = self.Params.field(shape=())
        self.stack = ti.Vector.field(2, ti.i32, shape=())  # the stack's run axis and cells
        self.scanned = ti.field(ti.i64, shape=())  # candidates the last pass scanned
        self.scans = ti.field(ti.i32, shape=())  # chaffs whose last pass queried the grid
        # Normals and grounded flags in the grid's entry order, gathered after each build,
        # so that the candidates of a query read contiguous memory, as its positions do
        self.sorted_normal = ti.Vector.field(3, rt.float, shape=chaff.capacity, layout=ti.Layout.SOA)
        self.sorted_grounded = ti.field(ti.i32, shape=chaff.capacity)
        # The wake that decided each chaff's last factor (``lead_wake``), -1 for none
        self.lead = ti.field(ti.i32, shape=chaff.capacity)
        self.lead.fill(-1)

    def set_stack(self, axis: int, run_cells: int) -> None:
        """The grid's layout while the cloud is dense: run axis ``axis`` with ``run_cells``
        cells per cutoff. A run starts with it, and with no lead wakes."""
        k = self.grid.fit_run_cells(run_cells)
        axis = axis if k > 1 else 0  # no finer cells: the plain layout throughout
        self.stack[None] = [axis, self.grid.set_run_axis(axis, k)]
        self.scanned[None] = 0
        self.scans[None] = 0
        self.lead.fill(-1)

    @ti.func
    def pick_layout(self):
        """The stack's layout for the next build when the last pass scanned more than
        DENSE_FROM candidates per chaff that queried the grid, the plain one (x first,
        cells of the cutoff) when fewer than DENSE_UNTIL: a serial top-level loop, before
        the build."""
        ti.loop_config(serialize=True)
        for _ in range(1):
            per_chaff = self.scanned[None] / ti.max(self.scans[None], 1)
            if self.grid.run_cells[None] == 1 and per_chaff > DENSE_FROM:
                self.grid.run_axis[None] = self.stack[None][0]
                self.grid.run_cells[None] = self.stack[None][1]
            elif self.grid.run_cells[None] > 1 and per_chaff < DENSE_UNTIL:
                self.grid.run_axis[None], self.grid.run_cells[None] = 0, 1
            self.scanned[None] = 0
            self.scans[None] = 0

    @ti.func
    def sort_chaffs(self):
        """sorted_normal, sorted_grounded from the grid just built: a top-level loop, serial
        where the grid's build is (kernels/grid.py)."""
        ti.loop_config(serialize=ti.static(self.grid.serial))
        for e in range(self.chaff.params[None].n):
            k = self.grid.entries[e]
            self.sorted_normal[e] = self.chaff.normal[k]
            self.sorted_grounded[e] = self.chaff.grounded[k]

    @ti.func
    def counts(self, p: ti.template(), j, k, grounded_k, r):
        """The exact test of who counts: k is another chaff than j, airborne (grounded_k
        is its flag), within the cutoff (r < cutoff)."""
        return (k != j) & (grounded_k == 0) & (r < p.cutoff)

    @ti.func
    def contribution(self, p: ti.template(), a_l, d, nv, a_j, w_j, nd_k):
        """c_k = a_l s / s_ref of a chaff of normal nd_k at offset d from j (eqs. 33-40;
        a_j, w_j of ``overlap_area``)."""
        return a_l * overlap_area(d, nv, nd_k, p.radius, a_j, w_j) / p.s_ref

    @ti.func
    def lead_wake(self, p: ti.template(), j, xj, nv, a_j, w_j, branch: ti.template()):
        """c of the wake that decided j's last factor (its factor 0 under ``product``, the
        strongest under ``strongest``) if it still counts, else 0. A hint only: under
        ``product`` a c >= 1 + LEAD_MARGIN gives the factor 0 whatever the other wakes,
        and under ``strongest`` a scan skips the wakes that cannot beat
        c (1 - LEAD_MARGIN) even at full overlap; either way the factor is the one a full
        scan gives, bit for bit (docs/model.md, "Interference")."""
        c = 0.0
        k = self.lead[j]
        if k >= 0:
            d = self.chaff.pos[k] - xj
            r = d.norm()
            if self.counts(p, j, k, self.chaff.grounded[k], r) and d.dot(nv) > 0.0:
                c = self.contribution(p, distance_factor(r / p.radius, p.cutoff / p.radius, branch),
                                      d, nv, a_j, w_j, self.chaff.normal[k])
        return c

    @ti.func
    def add_wakes(self, p: ti.template(), acc, floor, buf, nb, j, xj, nv, a_j, w_j,
                  branch: ti.template(), combine: ti.template()):
        """acc (the strongest contribution so far, their sum, or the product of the 1 - c)
        with the wakes of the grid entries buf[:nb], in order: the exact tests, eq. (40)'s
        a_l and the overlap area. Under ``strongest``, a wake that cannot beat the
        larger of acc and ``floor`` (below the strongest c) is skipped. Under
        ``strongest`` and ``product``, the wake that sets the strongest contribution or a
        factor 0 becomes j's ``lead``.

        Two loops: every entry's tests and contribution first, each on its own, then acc
        from them in order, with the decisions of a single loop and its result bit for
        bit; nothing in the first waits on acc (docs/performance.md, "Two loops over a
        batch")."""
        grid = self.grid
        q_cut = p.cutoff / p.radius
        full_bound = ti.math.pi * p.radius * p.radius / p.s_ref * (1.0 + 1e-12)  # s / s_ref <= this
        c = ti.Vector([0.0] * BATCH)
        a_l = ti.Vector([0.0] * BATCH)
        ok = ti.Vector([0] * BATCH, dt=ti.i32)
        for b in range(nb):
            e = buf[b]
            d = grid.sorted_pos[e] - xj
            r = d.norm()
            ok[b] = ti.select(self.counts(p, j, grid.entries[e], self.sorted_grounded[e], r), 1, 0)
            a_l[b] = distance_factor(r / p.radius, q_cut, branch)
            c[b] = self.contribution(p, a_l[b], d, nv, a_j, w_j, self.sorted_normal[e])
        for b in range(nb):
            if ti.static(combine == COMBINE_PRODUCT):
                if acc == 0.0:  # a factor 0 ends it: nothing can change
                    break
            if ok[b]:
                if ti.static(combine == COMBINE_STRONGEST):
                    # skip (exactly) a neighbour that cannot beat the best so far, or the
                    # floor, even at full overlap (s <= pi R^2)
                    if a_l[b] * full_bound > ti.max(acc, floor) and c[b] > acc:
                        acc = c[b]
                        self.lead[j] = grid.entries[buf[b]]
                elif ti.static(combine == COMBINE_PRODUCT):
                    acc *= ti.min(ti.max(1.0 - c[b], 0.0), 1.0)  # each wake passes 1 - c
                    if acc < p.zero_below:  # 0 to the precision of the drag it scales
                        acc = 0.0
                    if acc == 0.0:
                        self.lead[j] = grid.entries[buf[b]]
                else:
                    acc += c[b]
        return acc

    @ti.func
    def gather(self, p: ti.template(), acc, floor, j, xj, nv, a_j, w_j, inv_cell,
               branch: ti.template(), combine: ti.template(), window: ti.template()):
        """acc of ``add_wakes``, from acc (and ``floor``), over the neighbours ahead of j
        within the cutoff, and the entries scanned; ``window``: all of them, those nearer
        than NEAR_RADII R (in the cells of the ball of that radius, NEAR_BATCH to a
        buffer), or the others (each wake is in exactly one window: both test one r^2).

        It scans the cells of the bounding box of the cylinder of radius 2R ahead of j to
        the cutoff, widened against rounding, within the cells the cutoff reaches: j's own
        cell, then the rows across the run axis (kernels/grid.py), j's row in two runs
        around its cell. The cheap tests run without branches over up to BATCH entries at
        a time, and the entries that pass go to a buffer that ``add_wakes`` evaluates when
        full, and at once after j's own cell (docs/performance.md, "The dense phase")."""
        grid = self.grid
        apart2 = 4.0 * p.radius * p.radius * (1.0 + 1e-9)  # (2R)^2, widened against rounding
        cut2 = p.cutoff * p.cutoff * (1.0 + 1e-9)  # pre-filter; the exact test is r < cutoff
        near2 = NEAR_RADII * NEAR_RADII * p.radius * p.radius
        lo2 = near2 if ti.static(window == WINDOW_FAR) else -1.0
        hi2 = near2 if ti.static(window == WINDOW_NEAR) else cut2
        fill = NEAR_BATCH if ti.static(window == WINDOW_NEAR) else BATCH
        cj = grid.cell_of(xj, inv_cell)
        buf = ti.Vector([0] * BATCH, dt=ti.i32)
        nb = 0
        reach = p.cutoff * (1.0 + 1e-6) * nv
        pad = 2.0 * p.radius * (1.0 + 1e-6)
        if ti.static(window == WINDOW_NEAR):  # the ball of the near wakes
            reach, pad = ti.Vector([0.0, 0.0, 0.0]), NEAR_RADII * p.radius * (1.0 + 1e-6)
        around = ti.Vector([grid.run_cells[None], 1, 1])
        c_lo = ti.max(grid.cell_of(xj + ti.min(reach, 0.0) - pad, inv_cell), cj - around)
        c_hi = ti.min(grid.cell_of(xj + ti.max(reach, 0.0) + pad, inv_cell), cj + around)
        nx = c_hi[0] - c_lo[0] + 1
        nz = c_hi[2] - c_lo[2] + 1
        spanned = 0
        # j's own cell first (piece 0: a foil that a wake stops is most often stopped by
        # one a millimetre or two away, so that the scan under ``product`` ends early),
        # then the rows across the run axis, j's row in two runs around its cell
        rj = (cj[1] - c_lo[1]) * nz + cj[2] - c_lo[2]  # j's row
        for piece in range((c_hi[1] - c_lo[1] + 1) * nz + 2):
            if piece == 1 and nb > 0:  # j's own cell's wakes, at once
                acc = self.add_wakes(p, acc, floor, buf, nb, j, xj, nv, a_j, w_j, branch, combine)
                nb = 0
            c, n = cj, 1  # piece 0: j's own cell
            if piece == rj + 1:  # j's row: the cells before j's ...
                c, n = ti.Vector([c_lo[0], cj[1], cj[2]]), cj[0] - c_lo[0]
            elif piece == rj + 2:  # ... and after it
                c, n = cj + ti.Vector([1, 0, 0]), c_hi[0] - cj[0]
            elif piece > 0:
                row = piece - 1 - ti.select(piece > rj + 2, 1, 0)
                c, n = ti.Vector([c_lo[0], c_lo[1] + row // nz, c_lo[2] + row % nz]), nx
            ns = ti.select(n > 0, grid.run_spans(c, n), 0)
            for sp in range(ns):
                e_lo, e_hi = grid.run_span(c, n, sp, ns)
                spanned += e_hi - e_lo
                for run in range((e_hi - e_lo + BATCH - 1) // BATCH):
                    if ti.static(combine == COMBINE_PRODUCT):
                        if acc == 0.0:
                            break
                    # The cheap tests of up to BATCH entries, each on its own, then the
                    # entries that pass them into the buffer, in order
                    e0 = e_lo + run * BATCH
                    cnt = ti.min(BATCH, e_hi - e0)
                    near = ti.Vector([0] * BATCH, dt=ti.i32)
                    for i in range(cnt):
                        d = grid.sorted_pos[e0 + i] - xj
                        along = d.dot(nv)
                        r2 = d.norm_sqr()
                        # Ahead, within the cutoff, and the centre lines less than 2R
                        # apart: the projected discs have radii <= R, so they are apart
                        # beyond (eq. 35, l <= 0).
                        near[i] = ti.select((along > 0.0) & (r2 >= lo2) & (r2 < hi2)
                                            & (r2 - along * along < apart2), 1, 0)
                    for i in range(cnt):
                        if ti.static(combine == COMBINE_PRODUCT):
                            if acc == 0.0:
                                break
                        buf[nb] = e0 + i
                        nb += near[i]
                        if nb == fill:
                            acc = self.add_wakes(p, acc, floor, buf, nb, j, xj, nv, a_j, w_j, branch,
                                                 combine)
                            nb = 0
        acc = self.add_wakes(p, acc, floor, buf, nb, j, xj, nv, a_j, w_j, branch, combine)
        return acc, spanned

    @ti.func
    def factors(self, inv_cell, branch: ti.template(), combine: ti.template()):
        """Write chaff.ax, chaff.ay from the grid built on chaff.pos with cells of
        1 / inv_cell (the build's own value, so that both place a point in the same
        cell): a top-level loop of the kernel that calls it.

        Under ``product`` and ``strongest``, the wake that decided the last factor
        (``lead_wake``) is tried first: a chaff it still stops is done without a scan,
        and most chaffs of a dense cloud are stopped so (docs/performance.md, "Spread cells
        and lead wakes")."""
        chaff = self.chaff
        ti.loop_config(block_dim=32)  # small blocks: dense early clouds are uneven
        for j in range(chaff.params[None].n):
            p = self.params[None]
            ax = 1.0
            vr = chaff.vel[j] - chaff.air[j]
            if chaff.grounded[j] == 0 and vr.norm() > TINY:
                nv = vr / vr.norm()
                xj = chaff.pos[j]
                nd_j = chaff.normal[j]
                a_j, w_j = nd_j.dot(nv), nd_j.cross(nv)  # overlap_area's
                acc, spanned, queried = 0.0, 0, 1
                if ti.static(combine == COMBINE_SUM):
                    acc, spanned = self.gather(p, acc, 0.0, j, xj, nv, a_j, w_j, inv_cell, branch,
                                               combine, WINDOW_ALL)
                else:
                    lead = self.lead_wake(p, j, xj, nv, a_j, w_j, branch)
                    if ti.static(combine == COMBINE_STRONGEST):
                        self.lead[j] = -1  # until the scan finds one
                        acc, spanned = self.gather(p, acc, lead * (1.0 - LEAD_MARGIN), j, xj, nv,
                                                   a_j, w_j, inv_cell, branch, combine, WINDOW_ALL)
                    elif lead < 1.0 + LEAD_MARGIN:
                        self.lead[j] = -1
                        acc, spanned = self.gather(p, 1.0, 0.0, j, xj, nv, a_j, w_j, inv_cell, branch,
                                                   combine, WINDOW_NEAR)
                        if acc > 0.0:  # the far wakes
                            acc, far = self.gather(p, acc, 0.0, j, xj, nv, a_j, w_j, inv_cell,
                                                   branch, combine, WINDOW_FAR)
                            spanned += far
                    else:  # under product, the lead stops j: the factor 0
                        queried = 0
                if queried:
                    self.scanned[None] += spanned
                    self.scans[None] += 1
                if ti.static(combine == COMBINE_STRONGEST):
                    ax = 1.0 - acc
                elif ti.static(combine == COMBINE_PRODUCT):
                    ax = acc
                else:
                    ax = ti.max(1.0 - acc, p.min_factor)
            chaff.ax[j] = ax
            chaff.ay[j] = p.k_lift * ax

    @ti.kernel
    def refresh(self, inv_cell: float, branch: ti.template(), combine: ti.template()):
        self.pick_layout()
        self.grid.fill(self.chaff.pos, inv_cell)
        self.sort_chaffs()
        self.factors(inv_cell, branch, combine)

    @ti.kernel
    def refresh_step(self, inv_cell: float, branch: ti.template(), combine: ti.template(),
                     nsteps: ti.i32, adaptive: ti.template()):
        """``refresh``, then the step of kernels.dynamics over nsteps dt: one launch."""
        self.pick_layout()
        self.grid.fill(self.chaff.pos, inv_cell)
        self.sort_chaffs()
        self.factors(inv_cell, branch, combine)
        self.chaff.advance_all(nsteps, adaptive)
