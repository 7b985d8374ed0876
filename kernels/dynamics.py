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

LN2 = 0.6931471805599453
# Step-size control (Hairer, Norsett & Wanner, Solving ODEs I, sec. II.4): safety factor,
# bounds of the step's change per step; velocity floor of the error scale, m/s.
SAFETY, FAC_MIN, FAC_MAX = 0.9, 0.2, 5.0
V_FLOOR = 1.0
# Capacity classes of the fields: MIN_CAPACITY chaffs, then each GROWTH times the last
MIN_CAPACITY, GROWTH = 1 << 14, 2  # the fields hold at most twice the chaffs


def capacity(n: int) -> int:
    """The chaffs a field set holds for n live ones. The kernels loop over the live count
    (``params.n``), so every n of a class runs the kernels compiled for it, which Taichi's
    offline cache keeps from one process to the next (docs/performance.md, "Compilation")."""
    c = MIN_CAPACITY
    while c < n:
        c *= GROWTH
    return c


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


@ti.data_oriented
class ChaffFields:
    """SoA state of up to ``cap`` chaffs (``capacity``; the first ``params.n`` live) plus
    the coefficient and damping tables, and the step kernel, typed by the runtime ``rt``
    (taichi_chaff.runtime.Runtime)."""

    def __init__(self, rt, cap: int, coef_shape, damp_shape, stream_damp_shape, packets: bool = False):
        self.rt, self.capacity, self.packets = rt, cap, packets
        n = cap
        dtype = rt.float
        # Scalars of one simulation, in a 0-d struct field written once (``params``), which
        # each chaff copies into registers: an argument is packed anew at every launch
        # (docs/performance.md, "Kernel launches"). The switches of physics/terms.py's
        # ``Terms`` are members too (``<term>_on``, 0 or 1): every scenario runs the same
        # compiled kernels whichever terms it turns on (docs/performance.md, "Compilation").
        members = dict(
            aero_on=ti.i32, damping_on=ti.i32, euler_on=ti.i32, ground_on=ti.i32,
            plate_on=ti.i32, wake_on=ti.i32,
            n=ti.i32, dt=float, nsub=ti.i32, rho=float, sound=float, wind=rt.vec3, gravity=rt.vec3,
            mass=float, side_a=float, side_b=float, inertia=rt.vec3, cp_sign=float,
            damping_scale=float, ground_h=float, tab_origin=rt.vec3, tab_step=rt.vec3,
            rtol=float, dt_max=float, dt_min=float, rate_length=float,
            added_mass=float, cr=float, half_diag=float, nu=float, spin_friction=float,
            stream_damping=float, wake_c0=rt.vec3, wake_e=rt.vec3, wake_speed=float,
            wake_k=float, wake_r0sq=float, wake_s0=float, pk_pitch=float, pk_cd_end=float,
            pk_cd_side=float, pk_shed=float)
        self.Params = ti.types.struct(**{k: dtype if v is float else v for k, v in members.items()})
        self.params = self.Params.field(shape=())
        self.pos = ti.Vector.field(3, dtype, shape=n)
        self.vel = ti.Vector.field(3, dtype, shape=n)
        self.quat = ti.Vector.field(4, dtype, shape=n)
        self.omega = ti.Vector.field(3, dtype, shape=n)  # body frame
        self.normal = ti.Vector.field(3, dtype, shape=n)  # nd, kept for later stages
        self.air = ti.Vector.field(3, dtype, shape=n)  # air velocity at the last state
        self.clock = ti.field(dtype, shape=())  # time at the start of a launch (the wake's)
        self.grounded = ti.field(ti.i32, shape=n)
        # Interference factors a_x', a_y' of eq. (6); 1 = isolated chaff.
        self.ax = ti.field(dtype, shape=n)
        self.ay = ti.field(dtype, shape=n)
        self.coef = ti.Vector.field(3, dtype, shape=coef_shape)  # cx', cy', xF/c
        # E_x, E_z over u in still air (eq. 19), and over (u, xi) in the free stream (the plate
        # model's); both are there whatever the model, so that one layout serves every scenario
        self.damp = ti.Vector.field(2, dtype, shape=damp_shape)
        self.stream_damp = ti.Vector.field(2, dtype, shape=stream_damp_shape)
        # Adaptive stepping: each chaff's next trial step, and its accepted and rejected steps.
        self.h = ti.field(dtype, shape=n)
        self.accepted = ti.field(ti.i32, shape=n)
        self.rejected = ti.field(ti.i32, shape=n)
        # Packets (kernels/packets.py): foils in each entity, of them at launch, the leader and
        # release rank of a foil in a packet, foils shed and not yet released, exposed faces
        # (0-d without packets: no kernel reads them then)
        m = n if packets else ()
        self.count, self.size, self.owner, self.rank, self.faces = (
            ti.field(ti.i32, shape=m) for _ in range(5))
        self.shed = ti.field(dtype, shape=m)
        self.step = self._step_kernel()

    @ti.func
    def node(self, p: ti.template(), x, d: ti.template()):
        """Lower node index and fraction of x on axis d of the uniform table, clamped."""
        top = self.coef.shape[d] - 1
        u = ti.min(ti.max((x - p.tab_origin[d]) / p.tab_step[d], 0.0), top)
        i = ti.min(ti.cast(u, ti.i32), top - 1)  # u >= 0, so the cast floors
        return i, u - i

    @ti.func
    def lookup(self, p: ti.template(), m0, fm, alpha_deg, slip_deg):
        """Trilinear interpolation in the uniform (Mach, alpha, sideslip) table, clamped,
        at the Mach node m0 and fraction fm of ``node``."""
        a0, fa = self.node(p, alpha_deg, 1)
        s0, fs = self.node(p, slip_deg, 2)
        c = ti.static(self.coef)
        c00 = ti.math.mix(c[m0, a0, s0], c[m0, a0, s0 + 1], fs)
        c01 = ti.math.mix(c[m0, a0 + 1, s0], c[m0, a0 + 1, s0 + 1], fs)
        c10 = ti.math.mix(c[m0 + 1, a0, s0], c[m0 + 1, a0, s0 + 1], fs)
        c11 = ti.math.mix(c[m0 + 1, a0 + 1, s0], c[m0 + 1, a0 + 1, s0 + 1], fs)
        return ti.math.mix(ti.math.mix(c00, c01, fa), ti.math.mix(c10, c11, fa), fm)

    @ti.func
    def broadside_cx(self, m0, fm):
        """cx' at alpha = sideslip = 90 deg: both angle axes end there (physics/aero.py), so
        this is the trilinear lookup there, from two table entries instead of eight."""
        a, s = ti.static(self.coef.shape[1] - 1, self.coef.shape[2] - 1)
        return ti.math.mix(self.coef[m0, a, s][0], self.coef[m0 + 1, a, s][0], fm)

    @ti.func
    def damping_coeffs(self, wx, wz):
        """E_x, E_z at u = |wz| / (|wx| + |wz|): M_d = -c rho W' (E_x wx, 0, E_z wz)."""
        nd = self.damp.shape[0]
        s = ti.abs(wx) + ti.abs(wz)
        u = 0.0
        if s > 0.0:
            u = ti.abs(wz) / s * (nd - 1)
        i = ti.min(ti.cast(ti.floor(u), ti.i32), nd - 2)
        f = u - i
        return (1.0 - f) * self.damp[i, 0] + f * self.damp[i + 1, 0]

    @ti.func
    def stream_damping_coeffs(self, p: ti.template(), wx, wz, vn_abs):
        """E_x, E_z of the strip damping in the free stream at (u, xi), bilinear:
        M_d = -c rho (W' + |vn| / L) (E_x wx, 0, E_z wz) (physics/damping.py,
        ``stream_rate_table``; docs/model.md, "The quasi-steady plate model")."""
        nu, nx = ti.static(self.stream_damp.shape[0], self.stream_damp.shape[1])
        s = ti.abs(wx) + ti.abs(wz)
        u, xi = 0.0, 1.0
        if s > 0.0:
            u = ti.abs(wz) / s * (nu - 1)
        w = ti.sqrt(wx * wx + wz * wz) * p.half_diag
        if vn_abs + w > 0.0:
            xi = vn_abs / (vn_abs + w)
        xi *= nx - 1
        i = ti.min(ti.cast(u, ti.i32), nu - 2)
        j = ti.min(ti.cast(xi, ti.i32), nx - 2)
        fu, fx = u - i, xi - j
        d = ti.static(self.stream_damp)
        lo = ti.math.mix(d[i, j], d[i, j + 1], fx)
        hi = ti.math.mix(d[i + 1, j], d[i + 1, j + 1], fx)
        return ti.math.mix(lo, hi, fu)

    @ti.func
    def aero(self, p: ti.template(), i, nv, q_s, m0, fm, R):
        """Ground-frame force and lift moment about the centre; eqs. (1), (6), (9), (12).

        nv: unit relative air velocity (zero when the chaff is at rest in the air),
        q_s: dynamic pressure times plate area, (m0, fm): the Mach number's table node."""
        nl, nd, nh = R[:, 0], R[:, 1], R[:, 2]
        force = self.rt.vec3(0.0)
        moment = self.rt.vec3(0.0)
        # A chaff that the wakes ahead shield fully (a_x' = a_y' = 0, eqs. 40-41) has none:
        # its angles and table lookups are skipped, with the same step to the last bit
        # (docs/performance.md, "Shielded chaffs")
        if q_s > 0.0 and (self.ax[i] != 0.0 or self.ay[i] != 0.0):
            s = nd.dot(nv)
            # Angle of attack and sideslip (docs/model.md, "Angles and force directions"):
            alpha = ti.asin(ti.min(ti.abs(s), 1.0))  # alpha = arcsin|nd . nv|
            pl, ph = nl.dot(nv), nh.dot(nv)
            slip = ti.atan2(ti.abs(ph), ti.abs(pl))  # azimuth from x_b
            c = self.lookup(p, m0, fm, ti.math.degrees(alpha), ti.math.degrees(slip))
            force = -q_s * c[0] * self.ax[i] * nv
            perp = nd - s * nv  # normal's part perpendicular to nv, |perp| = cos(alpha)
            pn = perp.norm()
            ip = ti.sqrt(pl * pl + ph * ph)  # in-plane part of nv, = cos(alpha)
            if pn > TINY and ti.abs(s) > TINY:
                lift = -q_s * c[1] * self.ay[i] * ti.math.sign(s) / pn * perp
                force += lift
                if ip > TINY:
                    u = (pl * nl + ph * nh) / ip  # chord direction, toward the leading edge
                    cb, sb = ti.abs(pl) / ip, ti.abs(ph) / ip
                    chord = p.side_a * p.side_b / ti.max(p.side_b * cb, p.side_a * sb)
                    arm = p.cp_sign * (0.5 - c[2]) * chord  # c/2 - x_F (docs/model.md, "Lift moment")
                    moment = (arm * u).cross(lift)
        return force, moment

    @ti.func
    def plate_terms(self, p: ti.template(), i, vr, R, w, f):
        """The quasi-steady plate model's terms (docs/model.md, "The quasi-steady plate
        model"), at relative air velocity vr, attitude R and body-frame rate w, on the
        aerodynamic force f: the circulation due to rotation (thin-airfoil theory, C_R = pi
        of Andersen, Pesavento & Wang 2005; Helmbold's finite-span factor), acting at the
        centre, and the added mass of the plate along its normal. Returns the force that,
        over the plate's own mass, gives its acceleration less gravity."""
        nd = R[:, 1]
        wg = R @ w
        w_in = wg - wg.dot(nd) * nd  # in-plane rotation: the spin about nd sheds no circulation
        win2 = w[0] * w[0] + w[2] * w[2]
        if win2 > TINY * TINY and p.cr > 0.0:
            wn = ti.sqrt(win2)
            area = p.side_a * p.side_b
            chord = ti.max(p.side_b * ti.abs(w[0]), p.side_a * ti.abs(w[2])) / wn  # across the axis
            ar = area / (chord * chord)  # span along the axis over chord
            kappa = ar / (2.0 + ti.sqrt(ar * ar + 4.0))  # Helmbold: C_L,alpha / 2 pi
            f += (self.ay[i] * kappa * 0.25 * p.cr * p.rho * area * chord) * w_in.cross(vr)
        if p.added_mass > 0.0:
            # The fluid's impulse m_a nd (nd . vr) turns with the plate: -d/dt of it at
            # fixed vr; then (m + m_a nd nd^T) dv/dt = f + m g, solved by Sherman-Morrison.
            dn = wg.cross(nd)
            f -= p.added_mass * (dn * nd.dot(vr) + nd * dn.dot(vr))
            f -= (p.added_mass / (p.mass + p.added_mass)) * nd.dot(f + p.mass * p.gravity) * nd
        return f

    @ti.func
    def wake_along(self, p: ti.template(), c, e, x):
        """The far wake's air velocity at x behind the base c of a carrier moving along e
        (physics/wake.py; docs/model.md, "The carrier's wake")."""
        d = c - x
        s = d.dot(e)
        u = 0.0
        if s > 0.0:
            rh2 = ti.pow(p.wake_k * (s + p.wake_s0), 2.0 / 3.0)
            u = p.wake_speed * p.wake_r0sq / rh2 * ti.exp(-LN2 * (d.norm_sqr() - s * s) / rh2)
        return u * e

    @ti.func
    def air_at(self, p: ti.template(), x, t):
        """Air velocity at x, time t: the wind, plus the carrier's wake and its ground image."""
        out = p.wind
        if p.wake_on:
            c = p.wake_c0 + (p.wake_speed * t) * p.wake_e
            out += self.wake_along(p, c, p.wake_e, x)
            if p.ground_on:
                mirror = self.rt.vec3(1.0, -1.0, 1.0)
                image = c * mirror + self.rt.vec3(0.0, 2.0 * p.ground_h, 0.0)
                out += self.wake_along(p, image, p.wake_e * mirror, x)
        return out

    @ti.func
    def load(self, p: ti.template(), i, v, air, q, w):
        """Aerodynamic force (ground frame; with the plate model, the force that over the
        mass gives the acceleration less gravity), moment (body frame), broadside cx' (the
        damping's c of eq. 19) and, with the plate model, the normal air speed |nd . vr| and
        the skin friction's coefficient of the spin about the normal, at velocity v in
        air moving at air, attitude q and body rate w."""
        f = self.rt.vec3(0.0)
        m_b = self.rt.vec3(0.0)
        cbd = 0.0
        flow = self.rt.vec2(0.0)
        if p.aero_on:
            vr = v - air
            speed = vr.norm()
            nv = self.rt.vec3(0.0)
            q_s = 0.0
            if speed > TINY:
                nv = vr / speed
                q_s = 0.5 * p.rho * speed * speed * p.side_a * p.side_b
            m0, fm = self.node(p, speed / p.sound, 0)  # the Mach number, shared by both lookups
            R = quat_to_mat(q)
            f, m_g = self.aero(p, i, nv, q_s, m0, fm, R)
            m_b = R.transpose() @ m_g
            if p.damping_on:
                cbd = self.broadside_cx(m0, fm)
            if p.plate_on:
                f = self.plate_terms(p, i, vr, R, w, f)
                # the normal speed the strip damping sees: none with aero.stream_damping off
                vn = p.stream_damping * ti.abs(R[:, 1].dot(vr))
                flow = self.rt.vec2(vn, self.crossflow_friction(p, vr, R))
        return f, m_b, cbd, flow

    @ti.func
    def crossflow_friction(self, p: ti.template(), vr, R):
        """rho C_f U_t (J + J_perp): the spin about the normal's friction moment over w_y
        in the flow along the faces, U_t (docs/model.md, "The quasi-steady plate model",
        term 5): both faces, Blasius's C_f = 1.328 / sqrt(U_t c / nu), c = sqrt(a b)."""
        out = 0.0
        if p.spin_friction > 0.0:
            pl, ph = R[:, 0].dot(vr), R[:, 2].dot(vr)
            ut2 = pl * pl + ph * ph
            if ut2 > TINY * TINY:
                ut = ti.sqrt(ut2)
                a2, b2 = p.side_a * p.side_a, p.side_b * p.side_b
                area = p.side_a * p.side_b
                # J + J_perp over the area: polar moment plus the one across the flow
                jj = (a2 + b2 + (ph * ph * a2 + pl * pl * b2) / ut2) / 12.0
                cf = 1.328 / ti.sqrt(ut * ti.sqrt(area) / p.nu)
                out = p.rho * cf * ut * jj * area
        return out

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
