"""Interference of sec. 3.2 on the host: settings for the kernel, and a NumPy
brute-force implementation (eqs. 33-41) used as the oracle and for the paper's
Tables 2 and 3.
"""

from __future__ import annotations

import math

import numpy as np

from taichi_chaff.scenario.schema import Interference, Scenario

TINY = 1e-12
A_L_AT_R = 1.178  # eq. (40), first branch at r = R


def equivalent_radius(a: float, b: float) -> float:
    """Radius of the disc with the plate's area, sec. 3.2.1: R = sqrt(a b / pi)."""
    return math.sqrt(a * b / math.pi)


def reference_area(cfg: Interference, radius: float) -> float:
    """s_ref of a_x' = 1 - a_l s / s_ref: the full disc, or half of it."""
    full = math.pi * radius * radius
    return full if cfg.overlap_reference == "full_disc" else 0.5 * full


def next_pow2(n: int) -> int:
    return 1 << max(0, (n - 1).bit_length())


def default_table_size(n: int) -> int:
    """2N buckets, and at least the 64 (4 along each axis) that the grid needs."""
    return next_pow2(max(2 * n, 64))


def table_size(cfg: Interference, n: int) -> int:
    return cfg.table_size or default_table_size(n)


def distance_factor(q, q_cut: float, branch: str):
    """a_l(q = r/R) of eq. (40), with the chosen branch beyond R (docs/model.md, "Interference")."""
    q = np.asarray(q, float)
    first = -1.413 * q**4 + 2.968 * q**3 - 1.922 * q**2 + 0.489 * q + 1.056
    if branch == "printed":
        outer = -0.889 * q**2 + 0.896 * q + 0.952
    else:
        outer = A_L_AT_R * (1.0 - (q - 1.0) / (q_cut - 1.0)) ** 2
    return np.where(q <= 1.0, first, np.where(q < q_cut, outer, 0.0))


def _ellipse_radius(nd, nv, n, radius):
    """Eq. (34), vectorised over rows."""
    axis = np.cross(nd, nv)
    an = np.linalg.norm(axis, axis=-1)
    cphi = np.where(an > TINY, np.einsum("...i,...i", axis, n) / np.maximum(an, TINY), 1.0)
    s = np.einsum("...i,...i", nd, nv)
    return radius * np.sqrt(cphi**2 + s**2 * (1.0 - cphi**2))


def overlap_area(d, nv, nd_j, nd_k, radius: float):
    """Overlap area s of eqs. (33)-(39), vectorised over rows of (3,) vectors."""
    d, nv, nd_j, nd_k = (np.atleast_2d(np.asarray(x, float)) for x in (d, nv, nd_j, nd_k))
    along = np.einsum("ij,ij->i", d, nv)
    perp = d - along[:, None] * nv
    rp = np.linalg.norm(perp, axis=1)
    offset = rp > 1e-9 * radius
    inplane = nd_j - np.einsum("ij,ij->i", nd_j, nv)[:, None] * nv
    ip = np.linalg.norm(inplane, axis=1)
    # Fallback direction when nd_j is along nv: any unit vector perpendicular to nv.
    helper = np.where(np.abs(nv[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    anyperp = helper - np.einsum("ij,ij->i", helper, nv)[:, None] * nv
    anyperp /= np.linalg.norm(anyperp, axis=1, keepdims=True)
    n = np.where(offset[:, None], perp / np.maximum(rp, TINY)[:, None],
                 np.where((ip > TINY)[:, None], inplane / np.maximum(ip, TINY)[:, None], anyperp))
    t = np.cross(nv, d)
    tn = np.linalg.norm(t, axis=1)
    st = np.minimum(np.abs(np.einsum("ij,ij->i", nd_k, t)) / np.maximum(tn, TINY), 1.0)
    lam = np.where(offset, np.sqrt(1.0 - st**2), 1.0)
    r_j = _ellipse_radius(nd_j, nv, n, radius)
    r_k = _ellipse_radius(nd_k, nv, n, radius)
    l = r_k - rp + r_j
    l2 = 0.5 * l * radius / np.maximum(r_j, TINY)
    part = 2.0 * (radius**2 * np.arccos(np.clip((radius - l2) / radius, -1, 1))
                  - np.sqrt(np.maximum(2 * radius * l2 - l2**2, 0.0)) * (radius - l2))
    s = np.where((l2 < radius) & (r_j > TINY), part, math.pi * radius**2)
    return np.where(l > 0, s * lam, 0.0)


def combine(c: np.ndarray, cfg: Interference) -> float:
    """a_x' from the contributions c_k = a_l s / s_ref of the chaffs in front (docs/model.md)."""
    if cfg.combine == "strongest":
        return 1.0 - max(c.max(), 0.0)
    if cfg.combine == "product":  # each wake passes the fraction 1 - c_k, within [0, 1]
        factor = float(np.prod(np.clip(1.0 - c, 0.0, 1.0)))
        return 0.0 if factor < cfg.zero_below else factor
    return max(1.0 - c.sum(), cfg.min_factor)


def factors_bruteforce(pos, vel, nd, grounded, sc: Scenario, air=None) -> tuple[np.ndarray, np.ndarray]:
    """a_x', a_y' of every chaff by checking every pair: O(N^2), for tests; air: (N, 3) air
    velocity at each chaff, else the wind."""
    cfg = sc.interference
    radius = equivalent_radius(sc.chaff.side_a_m, sc.chaff.side_b_m)
    cutoff = cfg.cutoff_radii * radius
    s_ref = reference_area(cfg, radius)
    n = len(pos)
    ax = np.ones(n)
    vr = vel - (np.asarray(sc.atmosphere.wind_m_s) if air is None else air)
    speed = np.linalg.norm(vr, axis=1)
    for j in range(n):
        if grounded[j] or speed[j] <= TINY:
            continue
        nv = vr[j] / speed[j]
        d = pos - pos[j]
        r = np.linalg.norm(d, axis=1)
        sel = (d @ nv > 0) & (r < cutoff) & (grounded == 0)
        sel[j] = False
        if not sel.any():
            continue
        m = int(sel.sum())
        s = overlap_area(d[sel], np.tile(nv, (m, 1)), np.tile(nd[j], (m, 1)), nd[sel], radius)
        c = distance_factor(r[sel] / radius, cfg.cutoff_radii, cfg.distance_branch) * s / s_ref
        ax[j] = combine(c, cfg)
    return ax, cfg.lift_ratio * ax
