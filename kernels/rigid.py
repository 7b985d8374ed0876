"""Rigid-body kinematics of the chaff entities: unit quaternions (scalar last) and the
exact rotation of a body about its angular velocity."""

import taichi as ti

TINY = 1e-12


@ti.func
def quat_to_mat(q):
    """Rotation matrix of the unit quaternion q = (x, y, z, w); columns nl, nd, nh."""
    x, y, z, w = q[0], q[1], q[2], q[3]
    return ti.Matrix([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@ti.func
def quat_mul(p, q):
    """Hamilton product, scalar last."""
    return ti.Vector([
        p[3] * q[0] + p[0] * q[3] + p[1] * q[2] - p[2] * q[1],
        p[3] * q[1] - p[0] * q[2] + p[1] * q[3] + p[2] * q[0],
        p[3] * q[2] + p[0] * q[1] - p[1] * q[0] + p[2] * q[3],
        p[3] * q[3] - p[0] * q[0] - p[1] * q[1] - p[2] * q[2],
    ])


@ti.func
def rotate_about(q, w, h):
    """Rotate the body by |w| h about w (body frame): exact, eqs. (22)-(31) (docs/model.md, "Rotation")."""
    wn = w.norm()
    out = q
    if wn * h > TINY:
        half = 0.5 * wn * h
        sn, cs = 0.0, 0.0
        if half < 0.05:
            # Taylor series: the first omitted terms are below 1e-18 (round-off).
            x2 = half * half
            sn = half * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0))))
            cs = 1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0
                                                                        * (1.0 - x2 / 90.0))))
        else:
            sn, cs = ti.sin(half), ti.cos(half)
        dq = ti.Vector([0.0, 0.0, 0.0, cs])
        dq[0:3] = w * (sn / wn)
        out = quat_mul(q, dq)
    return out * (1.0 / out.norm())
