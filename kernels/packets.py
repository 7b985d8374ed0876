"""Device side of the launch packets (docs/model.md, "Packets").

A packet is a chaff entity whose ``count`` is above 1: the stack of foils that leaves the
tube as one brick. Its leader carries the brick's state; the other foils of the packet
are entities in the packet state (``grounded`` 2), each with its ``owner`` (the leader)
and ``rank`` (its place in the release order). The leader's step is Heun's method on the
brick's drag (the crossflow principle on each body axis, Hoerner 1965, ch. 3) and gravity,
with its spin held; its exposed faces shed foils at the rate of ``shed_rate``. The
release pass that follows the step, a top-level loop of the same kernel, starts each foil
whose rank the leader's shedding has reached at the leader's velocity, attitude and spin,
at the face it left.
"""

import taichi as ti

from taichi_chaff.kernels.rigid import TINY, quat_to_mat, rotate_about

IN_PACKET = 2  # the ``grounded`` code of a foil still in its packet


@ti.func
def brick_force(f: ti.template(), p: ti.template(), vr, R, n):
    """Aerodynamic force (ground frame) of a brick of n foils at relative air velocity vr
    and attitude R: on each body axis k, -q A_k C_k u_k |u_k| (u: the unit of vr in body
    axes), with the end faces (normal nd, a x b) at C_end and the sides at C_side."""
    speed = vr.norm()
    out = f.rt.vec3(0.0)
    if speed > TINY:
        u = R.transpose() @ (vr / speed)
        length = n * p.pk_pitch
        area = f.rt.vec3(length * p.side_b, p.side_a * p.side_b, p.side_a * length)
        cd = f.rt.vec3(p.pk_cd_side, p.pk_cd_end, p.pk_cd_side)
        q = 0.5 * p.rho * speed * speed
        out = R @ (-q * area * cd * u * ti.abs(u))
    return out


@ti.func
def exposed_faces(vr, nd):
    """Bit 1: the face of outward normal +nd sheds, bit 2: the face of -nd; a face sheds
    unless the flow meets it from the front (its outward normal along vr)."""
    s = nd.dot(vr)
    return ti.select(s <= 0.0, 1, 0) + ti.select(s >= 0.0, 2, 0)


@ti.func
def shed_rate(p: ti.template(), vr, nd):
    """Foils per second leaving the exposed faces: one per face every
    sqrt(2 d m / (A |C_p| q)) (docs/model.md, "Packets"), and the faces' bits."""
    faces = exposed_faces(vr, nd)
    nf = (faces & 1) + (faces >> 1)
    return nf * p.pk_shed * ti.sqrt(0.5 * p.rho * vr.norm_sqr()), faces


@ti.func
def shed_foils(p: ti.template(), x, vr, q, n, shed):
    """Of a packet of n foils at x, relative air velocity vr and attitude q, with shed
    foils not yet released: the foils it releases now (whole ones, all but the leader at
    most) leave it; its centre moves half a pitch away from the face of each. Returns the
    foils left, the fraction carried over, the exposed faces and the centre."""
    k = ti.min(ti.cast(ti.floor(shed), ti.i32), n - 1)
    nd = quat_to_mat(q)[:, 1]
    faces = exposed_faces(vr, nd)
    if faces == 1:
        x -= (0.5 * k * p.pk_pitch) * nd
    elif faces == 2:
        x += (0.5 * k * p.pk_pitch) * nd
    return n - k, shed - k, faces, x


@ti.func
def packet_step(f: ti.template(), p: ti.template(), x, v, q, w, air0, air1, h, n):
    """One Heun step of length h of a packet of n foils in air moving at air0 at its start
    and air1 at its end: the new position, velocity and attitude, the velocity's
    difference to the embedded Euler step and the larger air speed (for the error
    estimate), and the foils shed over the step (trapezoid rule on the rate)."""
    mass = n * p.mass
    R = quat_to_mat(q)
    a0 = brick_force(f, p, v - air0, R, n) / mass + p.gravity
    v1 = v + h * a0
    q1 = rotate_about(q, w, h)
    R1 = quat_to_mat(q1)
    a1 = brick_force(f, p, v1 - air1, R1, n) / mass + p.gravity
    v_new = v + 0.5 * h * (a0 + a1)
    x_new = x + 0.5 * h * (v + v_new)
    r0, _ = shed_rate(p, v - air0, R[:, 1])
    r1, _ = shed_rate(p, v_new - air1, R1[:, 1])
    speed = ti.max((v - air0).norm(), (v_new - air1).norm())
    return x_new, v_new, q1, 0.5 * h * (a1 - a0).norm(), speed, 0.5 * h * (r0 + r1)


@ti.func
def release_pass(f: ti.template()):
    """The foils in packets: each whose rank the leader's shedding has reached starts at
    the face it left, in the leader's state; the others ride with the leader (grounded
    with it). A top-level loop, after the step's."""
    for k in range(f.params[None].n):
        if f.grounded[k] == IN_PACKET:
            lead = f.owner[k]
            p = f.params[None]
            released = f.size[lead] - f.count[lead]
            if f.grounded[lead] == 1:
                f.pos[k], f.vel[k], f.grounded[k] = f.pos[lead], f.rt.vec3(0.0), 1
            elif f.rank[k] <= released:
                faces = f.faces[lead]
                side = 1.0
                if faces == 2 or (faces == 3 and f.rank[k] % 2 == 0):
                    side = -1.0
                nd = f.normal[lead]
                out = 0.5 * f.count[lead] + (released - f.rank[k]) + 0.5  # in pitches
                f.pos[k] = f.pos[lead] + (side * out * p.pk_pitch) * nd
                f.vel[k], f.quat[k], f.omega[k] = f.vel[lead], f.quat[lead], f.omega[lead]
                f.normal[k], f.air[k], f.h[k] = nd, f.air[lead], p.dt  # a foil's first trial step
                f.grounded[k], f.count[k] = 0, 1
            else:
                f.pos[k], f.vel[k] = f.pos[lead], f.vel[lead]
