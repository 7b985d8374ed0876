"""The aerodynamic force and moment of a chaff (sec. 2 of the paper; docs/model.md): the
uniform coefficient and damping tables' lookups and the load at a state, as device
functions of ``ChaffFields`` (kernels/dynamics.py), whose fields and parameters they read."""

import taichi as ti

from taichi_chaff.kernels.rigid import TINY, quat_to_mat


class Aerodynamics:
    """The table lookups and the load; a part of ``ChaffFields``."""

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
