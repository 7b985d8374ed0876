"""Aerodynamic damping moment of a rotating rectangular plate (strip model).

Strip model of eq. (19) of the paper: a plate of side ``a`` along x_b and side
``b`` along z_b (normal y_b) rotates with in-plane angular velocity
w' = (wx, 0, wz).  The element dA at p = (x, 0, z) moves along y_b with speed
g = vn + (w' x p)_y = vn + wz*x - wx*z and feels dF = -1/2 c rho g|g| dA along y_b, so

    M_x = +1/2 c rho  int z g|g| dA,    M_z = -1/2 c rho  int x g|g| dA,

over x in [-a/2, a/2], z in [-b/2, b/2].  Everything here is returned divided
by c rho.  The paper's closed forms (20)-(21) are not used: the integral is
evaluated directly.  The paper's plate rotates in still air, vn = 0; the
quasi-steady plate model (docs/model.md, "The quasi-steady plate model") adds the
free stream's normal component vn of the relative velocity (its own moment, of
vn|vn| alone, is zero: the integrand is odd).

For vn = 0, M is homogeneous of degree 2 in w'.  With W = |w'| and
theta = atan2(|wz|, |wx|) the rectangle's symmetry gives

    M_x = -W^2 sign(wx) Dx(theta),    M_z = -W^2 sign(wz) Dz(theta),

with Dx, Dz >= 0; ``damping_table`` tabulates Dx, Dz and ``damping_moment``
interpolates them.
"""

from __future__ import annotations

import numpy as np

# For fixed z, g|g| = +-g^2 is quadratic in x on each side of the kink g = 0,
# so x * g|g| is cubic: 2 Gauss-Legendre nodes per piece are exact (degree 3).
_X_NODES, _X_WEIGHTS = np.polynomial.legendre.leggauss(2)
# Between the z values where the kink line crosses x = +-a/2, the x-integral is
# a polynomial in z of degree <= 4 (the kink position is linear in z), times z
# for M_x: degree <= 5, integrated exactly by 4 nodes (exact to degree 7).
_Z_NODES, _Z_WEIGHTS = np.polynomial.legendre.leggauss(4)


def _gauss(lo, hi, nodes, weights):
    """Gauss-Legendre nodes and weights mapped onto [lo, hi] (broadcast)."""
    half = 0.5 * (hi - lo)[..., None]
    mid = 0.5 * (hi + lo)[..., None]
    return mid + half * nodes, half * weights


def _strip_moment(a, b, wx, wz, vn=0.0):
    """Vectorised (M_x, M_z) / (c rho) over broadcast arrays wx, wz, vn."""
    wx, wz, vn = np.broadcast_arrays(*(np.asarray(v, float) for v in (wx, wz, vn)))
    wx, wz, vn = wx[..., None], wz[..., None], vn[..., None]
    ha, hb = 0.5 * a, 0.5 * b

    # z breakpoints: the kink line g = 0 meets x = -+a/2 at z = (vn -+ wz a/2) / wx.
    with np.errstate(divide="ignore", invalid="ignore"):
        z1 = np.where(wx == 0.0, -np.inf, (vn - wz * ha) / wx)
        z2 = np.where(wx == 0.0, np.inf, (vn + wz * ha) / wx)
    zlo = np.clip(np.minimum(z1, z2), -hb, hb)
    zhi = np.clip(np.maximum(z1, z2), -hb, hb)
    zbreak = np.concatenate([np.full_like(zlo, -hb), zlo, zhi, np.full_like(zlo, hb)], -1)
    z, zwt = _gauss(zbreak[..., :-1], zbreak[..., 1:], _Z_NODES, _Z_WEIGHTS)
    z, zwt = z.reshape(*z.shape[:-2], -1), zwt.reshape(*zwt.shape[:-2], -1)

    # x breakpoint at the kink x0 = (wx*z - vn)/wz, clipped to the plate (none if wz = 0).
    with np.errstate(divide="ignore", invalid="ignore"):
        x0 = np.where(wz == 0.0, ha, np.clip((wx * z - vn) / wz, -ha, ha))
    xl, wl = _gauss(np.full_like(x0, -ha), x0, _X_NODES, _X_WEIGHTS)
    xr, wr = _gauss(x0, np.full_like(x0, ha), _X_NODES, _X_WEIGHTS)
    x = np.concatenate([xl, xr], -1)
    xwt = np.concatenate([wl, wr], -1)

    g = vn[..., None] + wz[..., None] * x - wx[..., None] * z[..., None]
    f = g * np.abs(g) * xwt
    mx = 0.5 * np.sum(zwt * z * f.sum(-1), -1)
    mz = -0.5 * np.sum(zwt * (x * f).sum(-1), -1)
    return mx, mz


def strip_moment(a: float, b: float, wx: float, wz: float, vn: float = 0.0) -> tuple[float, float]:
    """(M_x, M_z) / (c rho) of the strip model, eq. (19), for an a x b plate whose
    centre moves at vn along its normal relative to the air (0 in eq. 19).

    For each z the integrand is piecewise polynomial in x with a kink at g = 0;
    x is integrated exactly by Gauss-Legendre on each side of the kink, and z
    by Gauss-Legendre split where the kink leaves the rectangle, which is exact
    up to rounding.
    """
    mx, mz = _strip_moment(a, b, wx, wz, vn)
    return float(mx), float(mz)


def damping_table(a: float, b: float, n: int = 181) -> np.ndarray:
    """Array of shape (n, 2): Dx(theta), Dz(theta) on theta = linspace(0, pi/2, n).

    Evaluated at unit W with wx, wz >= 0, where Dx = -M_x and Dz = -M_z.
    """
    theta = np.linspace(0.0, 0.5 * np.pi, n)
    mx, mz = _strip_moment(a, b, np.cos(theta), np.sin(theta))
    return np.stack([-mx, -mz], axis=-1)


def damping_moment(table: np.ndarray, wx, wz):
    """(M_x, M_z) / (c rho) from a ``damping_table``, vectorised over wx, wz.

    Linear interpolation in theta = atan2(|wz|, |wx|), scaled by W^2 with the
    signs of wx and wz; exactly zero at W = 0.
    """
    table = np.asarray(table, float)
    wx, wz = np.asarray(wx, float), np.asarray(wz, float)
    w2 = wx * wx + wz * wz
    theta = np.arctan2(np.abs(wz), np.abs(wx))
    grid = np.linspace(0.0, 0.5 * np.pi, table.shape[0])
    dx = np.interp(theta, grid, table[:, 0])
    dz = np.interp(theta, grid, table[:, 1])
    return -w2 * np.sign(wx) * dx, -w2 * np.sign(wz) * dz


STILL_NODES = 257  # nodes of ``rate_table``'s u
STREAM_NODES = (129, 33)  # of ``stream_rate_table``'s (u, xi)


def rate_table(a: float, b: float, n: int = STILL_NODES) -> np.ndarray:
    """Array (n, 2) of E_x, E_z on u = linspace(0, 1, n), in the linear form

        M_x = -c rho W E_x wx,    M_z = -c rho W E_z wz,

    i.e. E_x = Dx / cos(theta), E_z = Dz / sin(theta), tabulated against the
    trig-free parameter u = |wz| / (|wx| + |wz|) (theta = atan2(u, 1 - u)), which
    the kernel computes without an arctangent. Both stay finite at the ends (the
    moment is linear in the small component); the end values are taken 1e-7 rad
    inside. This form lets the kernel integrate the quadratic damping
    semi-implicitly, w / (1 + h c rho W E / I) (docs/model.md, "Rotation").
    """
    u = np.linspace(0.0, 1.0, n)
    theta = np.arctan2(u, 1.0 - u)
    tx = np.minimum(theta, 0.5 * np.pi - 1e-7)
    tz = np.maximum(theta, 1e-7)
    mx, _ = _strip_moment(a, b, np.cos(tx), np.sin(tx))
    _, mz = _strip_moment(a, b, np.cos(tz), np.sin(tz))
    return np.stack([-mx / np.cos(tx), -mz / np.sin(tz)], axis=-1)


def rate_parameter(wx, wz):
    """u = |wz| / (|wx| + |wz|) in [0, 1], the abscissa of ``rate_table`` (0 at W = 0)."""
    s = np.abs(wx) + np.abs(wz)
    return np.abs(wz) / np.where(s > 0, s, 1.0)


def stream_rate_table(a: float, b: float, n: int = STREAM_NODES[0],
                      n_xi: int = STREAM_NODES[1]) -> np.ndarray:
    """Array (n, n_xi, 2) of E_x, E_z with the free stream's normal component vn, in the
    linear form

        M_x = -c rho (W + |vn| / L) E_x wx,    M_z = -c rho (W + |vn| / L) E_z wz,

    on u = |wz| / (|wx| + |wz|) (as ``rate_table``) and xi = |vn| / (|vn| + W L), both
    linspace(0, 1), L = sqrt(a^2 + b^2) / 2 the half diagonal. xi = 0 is ``rate_table``
    (still air); for xi >= 1/2, |vn| >= |w' x p| over the whole plate, the moment is
    exactly linear in w' (-c rho |vn| (int z^2 dA) wx for M_x), and E is linear in xi, so
    the kernel's bilinear lookup is exact there. The moment is even in vn (the plate's
    symmetry), so |vn| is the abscissa.
    """
    half_diag = 0.5 * np.hypot(a, b)
    u = np.linspace(0.0, 1.0, n)[:, None]
    xi = np.linspace(0.0, 1.0, n_xi)[None, :]
    theta = np.arctan2(u, 1.0 - u)
    tx = np.minimum(theta, 0.5 * np.pi - 1e-7)
    tz = np.maximum(theta, 1e-7)
    w_mag = (1.0 - xi) / half_diag  # scaled so that W + |vn| / L = 1 / L
    mx, _ = _strip_moment(a, b, w_mag * np.cos(tx), w_mag * np.sin(tx), xi)
    _, mz = _strip_moment(a, b, w_mag * np.cos(tz), w_mag * np.sin(tz), xi)
    with np.errstate(divide="ignore", invalid="ignore"):
        ex = -mx * half_diag / (w_mag * np.cos(tx))
        ez = -mz * half_diag / (w_mag * np.sin(tz))
    # xi = 1 (W = 0): the linear limit, E = L int r^2 dA.
    ex[:, -1] = half_diag * a * b**3 / 12.0
    ez[:, -1] = half_diag * b * a**3 / 12.0
    return np.stack([ex, ez], axis=-1)
