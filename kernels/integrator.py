"""Device side of the chaff motion model: fields (SoA) and the step kernel.

One step of length h, per chaff (docs/model.md, "Time stepping"): Heun's method (the
explicit trapezoid rule) for the translation, with the rotation Strang-split inside it.
Force and moment at the start; rotation sub-steps: half kick of omega at a fixed attitude
(midpoint rates, the damping integrated exactly), exact rotation of the triad about omega
(unit quaternion), force and moment at the new attitude and at the Euler predictor of the
velocity there, half kick. The velocity takes the trapezoid mean of the accelerations, the
position the mean of the velocities (exact for constant acceleration); then the ground plane.
With ``time.rtol`` each chaff sizes its own steps from the difference to the embedded
first-order (Euler) solution, between two synchronisation points (interference refreshes,
output and frame times). With ``aero.model:
quasi_steady`` (the ``plate`` switch) the force and moment gain the plate model's terms
(docs/model.md, "The quasi-steady plate model").
"""

import taichi as ti

from taichi_chaff.kernels import packets
from taichi_chaff.kernels.rigid import TINY, quat_to_mat, rotate_about

# Step-size control (Hairer, Norsett & Wanner, Solving ODEs I, sec. II.4): safety factor,
# bounds of the step's change per step; velocity floor of the error scale, m/s.
SAFETY, FAC_MIN, FAC_MAX = 0.9, 0.2, 5.0
V_FLOOR = 1.0


@ti.func
def damps(p: ti.template(), c: ti.template()):
    """Whether the damping acts on component c of omega: w_x and w_z always, w_y with the
    plate model (a constant but for c = 1)."""
    out = 1
    if ti.static(c == 1):
        out = p.plate_on
    return out


@ti.func
def semi_implicit(p: ti.template(), w, hh, acc, kd):
    """w advanced by hh with the rate acc explicit and the damping rates kd (of w_x,
    w_y, w_z; w_y's only with the plate model) implicit: (w + hh acc) / (1 + hh k)."""
    out = w + hh * acc
    for c in ti.static(range(3)):
        if damps(p, c):
            out[c] /= 1.0 + hh * kd[c]
    return out


@ti.func
def damped(p: ti.template(), w, hh, acc, kd):
    """w advanced by hh with the rate acc and the damping rates kd (of w_x, w_y, w_z;
    w_y's only with the plate model) held constant, exactly: w e^-z + hh acc (1 - e^-z)
    / z, z = hh k (exponential Euler; the series below z = 0.01, where the quotient
    loses digits)."""
    out = w + hh * acc
    for c in ti.static(range(3)):
        if damps(p, c):
            z = hh * kd[c]
            e = ti.exp(-z)
            phi = 1.0 - z / 2.0 * (1.0 - z / 3.0 * (1.0 - z / 4.0 * (1.0 - z / 5.0)))
            if z >= 0.01:
                phi = (1.0 - e) / z
            out[c] = w[c] * e + hh * acc[c] * phi
    return out


class Integrator:
    """The step of every chaff and its kernels; a part of ``ChaffFields``."""

    @ti.func
    def rates(self, p: ti.template(), w, m_b, cbd, flow):
        """Terms of dw/dt at w for a fixed attitude: the inertia (principal moments, or
        the scalar J about the rotation axis of eqs. 16-18), the gyroscopic term of
        Euler's equations, and the strip-damping rates k_x, k_z of eq. (19) over the
        real rectangle (dw_x/dt = -k_x w_x, quadratic in |w|; with the plate model, in the
        free stream's normal speed flow[0] as well, and the skin friction's rate k_y of the
        spin about the normal, from flow[1] and von Karman's rotating disk)."""
        i_eff = p.inertia
        gyro = self.rt.vec3(0.0)
        if p.euler_on:
            gyro = w.cross(p.inertia * w) / p.inertia
        else:  # J = I . d^2 with d the unit axis: w, else the moment, else y_b
            j = p.inertia[1]
            w2, m2 = w.norm_sqr(), m_b.norm_sqr()
            if w2 > TINY * TINY:
                j = p.inertia.dot(w * w) / w2
            elif m2 > TINY * TINY:
                j = p.inertia.dot(m_b * m_b) / m2
            i_eff = self.rt.vec3(j)
        kd = self.rt.vec3(0.0)
        if p.damping_on:
            wn = ti.sqrt(w[0] * w[0] + w[2] * w[2])
            e = self.rt.vec2(0.0)
            c = p.damping_scale * cbd * p.rho
            ky = 0.0
            if p.plate_on:
                e = self.stream_damping_coeffs(p, w[0], w[2], flow[0])
                c *= wn + flow[0] / p.half_diag
                if p.spin_friction > 0.0:
                    # von Karman's disk of equal area, both faces: M = 1/2 rho w^2 R^5 C_M,
                    # C_M = 3.87 / sqrt(w R^2 / nu), so M / w = 1.935 rho R^4 sqrt(nu w);
                    # plus the crossflow's term
                    r2 = p.side_a * p.side_b / ti.math.pi
                    disk = 1.935 * p.rho * r2 * r2 * ti.sqrt(p.nu * ti.abs(w[1]))
                    ky = (disk + flow[1]) / i_eff[1]
            else:
                e = self.damping_coeffs(w[0], w[2])
                c *= wn
            kd = self.rt.vec3(c * e[0] / i_eff[0], ky, c * e[1] / i_eff[2])
        return m_b / i_eff - gyro, kd

    @ti.func
    def kick(self, p: ti.template(), w, m_b, hh, cbd, flow):
        """Angular velocity over hh at a fixed attitude, second order: the rates at the
        midpoint w(hh/2) of a semi-implicit predictor, w / (1 + k hh / 2), held over hh
        with the damping integrated exactly (``damped``: exponential midpoint), so that
        a stiff damping neither destabilises nor flips the sign of w (docs/model.md,
        "Rotation"). Also returns the rates at w (for the error estimate)."""
        acc, kd = self.rates(p, w, m_b, cbd, flow)
        w_mid = semi_implicit(p, w, 0.5 * hh, acc, kd)
        acc_mid, kd_mid = self.rates(p, w_mid, m_b, cbd, flow)
        return damped(p, w, hh, acc_mid, kd_mid), acc, kd

    @ti.func
    def advance_one(self, p: ti.template(), i, x, v, q, w, t, h, adaptive: ti.template()):
        """One step of length h of chaff i from state (x, v, q, w) at time t: the new state
        and, when adaptive, the error estimate scaled by the tolerance (accept at <= 1).

        Rotation sub-steps of hs = h / nsub, Strang-split: half kick, exact rotation of
        the triad about omega, half kick; each sub-step's end is evaluated at the Euler
        predictor of the velocity, v + t a(start), in the air at the Euler predictor of the
        position, and its moment starts the next sub-step. The velocity takes the trapezoid
        mean of the accelerations over the sub-step ends (Heun's method for nsub = 1), the
        position the mean velocity."""
        hs = h / p.nsub
        air0 = self.air_at(p, x, t)
        air = air0
        f, m_b, cbd, flow = self.load(p, i, v, air0, q, w)
        a0 = f / p.mass + p.gravity
        f_sum = 0.5 * f
        w0 = w
        acc0, kd0 = self.rt.vec3(0.0), self.rt.vec3(0.0)
        turn = self.rt.vec3(0.0)  # the rotation vector's departure from Euler's, h w0
        for k in range(p.nsub):
            w, acc, kd = self.kick(p, w, m_b, 0.5 * hs, cbd, flow)
            if k == 0:
                acc0, kd0 = acc, kd
            q = rotate_about(q, w, hs)
            turn += hs * (w - w0)
            if p.wake_on:
                air = self.air_at(p, x + (k + 1) * hs * v, t + (k + 1) * hs)
            f, m_b, cbd, flow = self.load(p, i, v + (k + 1) * hs * a0, air, q, w)
            f_sum += (0.5 if k == p.nsub - 1 else 1.0) * f
            w, acc, kd = self.kick(p, w, m_b, 0.5 * hs, cbd, flow)
        a = f_sum / (p.nsub * p.mass) + p.gravity
        v_new = v + h * a
        x_new = x + 0.5 * h * (v + v_new)
        err = 0.0
        if ti.static(adaptive):
            # Differences to the embedded Euler step (semi-implicit in the damping), each
            # over its scale (docs/model.md, "Time stepping").
            speed = ti.max((v - air0).norm(), (v_new - air).norm())
            e_v = h * (a - a0).norm() / (speed + V_FLOOR)
            e_w = (w - semi_implicit(p, w0, h, acc0, kd0)).norm() / (
                ti.max(w0.norm(), w.norm()) + speed / p.rate_length + TINY)
            err = ti.max(ti.max(e_v, e_w), turn.norm()) / p.rtol
        return x_new, v_new, q, w, err

    @ti.func
    def land(self, p: ti.template(), x, v, w, g):
        """Ground plane: a chaff at or below it stops there, grounded."""
        if p.ground_on:
            if x[1] <= p.ground_h:
                x[1] = p.ground_h
                v = self.rt.vec3(0.0)
                w = self.rt.vec3(0.0)
                g = 1
        return x, v, w, g

    @ti.func
    def advance_entity(self, p: ti.template(), i, x, v, q, w, t, h, n_in, adaptive: ti.template()):
        """``advance_one`` for a foil; with packets, the packet's step (kernels/packets.py)
        for an entity of n_in > 1 foils. Also returns the foils shed over the step."""
        x1, v1, q1, w1, err, shed = x, v, q, w, 0.0, 0.0
        if ti.static(self.packets):
            if n_in > 1:
                air0 = self.air_at(p, x, t)
                air1 = self.air_at(p, x + h * v, t + h)
                dv, speed = 0.0, 0.0
                x1, v1, q1, dv, speed, shed = packets.packet_step(self, p, x, v, q, w, air0, air1, h,
                                                                  n_in)
                if ti.static(adaptive):
                    err = dv / (speed + V_FLOOR) / p.rtol
            else:
                x1, v1, q1, w1, err = self.advance_one(p, i, x, v, q, w, t, h, adaptive)
        else:
            x1, v1, q1, w1, err = self.advance_one(p, i, x, v, q, w, t, h, adaptive)
        return x1, v1, q1, w1, err, shed

    @ti.func
    def shed_after(self, p: ti.template(), x, v, q, t, n_in, shed, faces):
        """With packets, what a packet of n_in > 1 foils releases after a step ending at time
        t, in the air there (``packets.shed_foils``): the foils left, the fraction carried
        over, the exposed faces and its centre; else these unchanged."""
        if ti.static(self.packets):
            if n_in > 1:
                air = self.air_at(p, x, t)
                n_in, shed, faces, x = packets.shed_foils(p, x, v - air, q, n_in, shed)
        return n_in, shed, faces, x

    @ti.func
    def advance_all(self, nsteps, adaptive: ti.template()):
        """Advance every airborne chaff by nsteps steps of dt or, adaptive, over the span
        nsteps dt in steps of its own (HNW I, sec. II.4; docs/model.md); with packets, then
        release the foils they shed. Top-level loops of the kernel that calls it."""
        ti.loop_config(block_dim=32)  # small blocks: a 1000-chaff cloud still fills every core
        for i in range(self.params[None].n):
            p = self.params[None]
            x, v, q, w = self.pos[i], self.vel[i], self.quat[i], self.omega[i]
            g = self.grounded[i]
            t0 = 0.0
            if p.wake_on:
                t0 = self.clock[None]
            n_in, shed, faces = 1, 0.0, 0
            if ti.static(self.packets):
                n_in, shed, faces = self.count[i], self.shed[i], self.faces[i]
            if ti.static(adaptive):
                span = nsteps * p.dt
                h, t = self.h[i], 0.0
                n_acc, n_rej = 0, 0
                fac_max = FAC_MAX
                while g == 0 and t < span:
                    rest = span - t
                    hh = h
                    if h >= rest:
                        hh = rest
                    elif 2.0 * h > rest:  # two equal steps rather than a sliver
                        hh = 0.5 * rest
                    x1, v1, q1, w1, err, d_shed = self.advance_entity(p, i, x, v, q, w, t0 + t, hh,
                                                                      n_in, adaptive)
                    fac = SAFETY / ti.sqrt(ti.max(err, 1e-12))  # error ~ h^2 (order 1 estimate)
                    if err <= 1.0 or hh <= p.dt_min or err != err:  # NaN: the driver stops
                        x, v, q, w = x1, v1, q1, w1
                        t = span if hh == rest else t + hh
                        n_in, shed, faces, x = self.shed_after(p, x, v, q, t0 + t, n_in, shed + d_shed,
                                                               faces)
                        x, v, w, g = self.land(p, x, v, w, g)
                        h = ti.min(hh * ti.min(ti.max(fac, FAC_MIN), fac_max), p.dt_max)
                        fac_max = FAC_MAX
                        n_acc += 1
                    else:
                        h = ti.max(hh * ti.max(fac, FAC_MIN), p.dt_min)
                        fac_max = 1.0  # no growth right after a rejection (HNW I, II.4)
                        n_rej += 1
                self.h[i] = h
                self.accepted[i] += n_acc
                self.rejected[i] += n_rej
            else:
                for k in range(nsteps):
                    if g == 0:
                        x, v, q, w, err, d_shed = self.advance_entity(p, i, x, v, q, w, t0 + k * p.dt,
                                                                      p.dt, n_in, adaptive)
                        n_in, shed, faces, x = self.shed_after(p, x, v, q, t0 + (k + 1) * p.dt, n_in,
                                                               shed + d_shed, faces)
                        x, v, w, g = self.land(p, x, v, w, g)
            self.pos[i], self.vel[i], self.quat[i], self.omega[i] = x, v, q, w
            self.normal[i] = quat_to_mat(q)[:, 1]
            self.grounded[i] = g
            if p.wake_on:
                self.air[i] = self.air_at(p, x, t0 + nsteps * p.dt)
            if ti.static(self.packets):
                self.count[i], self.shed[i], self.faces[i] = n_in, shed, faces
        if ti.static(self.packets):
            packets.release_pass(self)

    def _step_kernel(self):
        @ti.kernel
        def step(nsteps: ti.i32, adaptive: ti.template()):
            self.advance_all(nsteps, adaptive)

        return step
