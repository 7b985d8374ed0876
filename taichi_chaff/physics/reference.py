"""Plain NumPy implementation of one step: the oracle for the Taichi kernel.

Written independently of ``kernels/dynamics.py`` from the same equations
(docs/model.md); vectorised over chaffs, for small N and for the benchmark.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import RegularGridInterpolator
from scipy.spatial.transform import Rotation

from taichi_chaff.physics.aero import UniformTable, scenario_table
from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.physics.damping import rate_parameter, rate_table, stream_rate_table
from taichi_chaff.physics.interference import factors_bruteforce
from taichi_chaff.physics.launcher import CloudState, carrier_speed
from taichi_chaff.physics.packets import PacketModel
from taichi_chaff.physics.solver import G0, added_mass, model_inertia
from taichi_chaff.physics.terms import Terms
from taichi_chaff.physics.wake import WakeModel, air_velocity
from taichi_chaff.scenario.schema import Scenario

_TINY = 1e-12


def _dot(u, v):
    return np.einsum("ij,ij->i", u, v)


class ReferenceStep:
    def __init__(self, sc: Scenario):
        self.sc = sc
        self.table: UniformTable = scenario_table(sc.aero).device_table()
        atm = isa(sc.atmosphere.altitude_m, sc.atmosphere.temperature_offset_k)
        self.rho, self.sound = atm.density_kg_m3, atm.sound_speed_m_s
        self.nu = atm.kinematic_viscosity_m2_s
        self.mass = sc.chaff.mass_kg
        self.inertia = model_inertia(sc, self.rho)
        self.cp_sign = 1.0 if sc.aero.cp_arm == "physical" else -1.0
        a, b = sc.chaff.side_a_m, sc.chaff.side_b_m
        # The quasi-steady plate model (docs/model.md, "The quasi-steady plate model").
        self.terms = Terms.of(sc)
        self.wake = WakeModel.of(sc, carrier_speed(sc)) if self.terms.wake else None
        self.added_mass = added_mass(self.rho, a, b)[0] if self.terms.plate and sc.aero.added_mass else 0.0
        self.half_diag = 0.5 * np.hypot(a, b)
        # The damping's E table of the model: in the free stream (u, xi), or in still air (u).
        if self.terms.plate:
            stream = stream_rate_table(a, b)
            self.stream_rates = RegularGridInterpolator(
                (np.linspace(0, 1, stream.shape[0]), np.linspace(0, 1, stream.shape[1])), stream)
        else:
            self.rates_table = rate_table(a, b)

    def coefficients(self, mach, alpha_deg, slip_deg):
        """Trilinear lookup in the uniform table, clamped: (N, 3) = cx', cy', xF/c."""
        vals = self.table.values
        u = (np.stack([mach, alpha_deg, slip_deg], -1) - self.table.origin) / self.table.step
        shape = np.array(vals.shape[:3])
        u = np.clip(u, 0.0, shape - 1.0)
        i = np.minimum(np.floor(u).astype(int), shape - 2)
        f = u - i
        out = 0.0
        for c in range(8):
            bits = [(c >> d) & 1 for d in range(3)]
            w = np.prod([f[:, d] if bits[d] else 1 - f[:, d] for d in range(3)], axis=0)
            out = out + w[:, None] * vals[i[:, 0] + bits[0], i[:, 1] + bits[1], i[:, 2] + bits[2]]
        return out

    def interference(self, st: CloudState, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """a_x', a_y' = k a_x' of every chaff at time t by brute force; ones when disabled
        (an isolated chaff has no interference factors, so k of eq. 41 does not apply)."""
        sc = self.sc
        if not self.terms.interference:
            ones = np.ones(len(st.pos))
            return ones, ones
        return factors_bruteforce(st.pos, st.vel, st.triad()[:, :, 1], st.grounded, sc,
                                  self.air(st.pos, t))

    def air(self, x, t: float) -> np.ndarray:
        """(N, 3) air velocity at x, time t: the wind, plus the carrier's wake."""
        return air_velocity(self.sc.atmosphere.wind_m_s, self.wake, x, t)

    def aero(self, v, R, ax, ay, air):
        """Force (ground), lift moment about the centre (ground), broadside cx', in air
        moving at air."""
        sc = self.sc
        a, b = sc.chaff.side_a_m, sc.chaff.side_b_m
        nl, nd, nh = R[:, :, 0], R[:, :, 1], R[:, :, 2]
        vr = v - air
        speed = np.linalg.norm(vr, axis=1)
        moving = speed > _TINY
        nv = vr / np.where(moving, speed, 1.0)[:, None]
        s = _dot(nd, nv)
        pl, ph = _dot(nl, nv), _dot(nh, nv)
        alpha = np.degrees(np.arcsin(np.minimum(np.abs(s), 1.0)))
        slip = np.degrees(np.arctan2(np.abs(ph), np.abs(pl)))
        mach = speed / self.sound
        c = self.coefficients(mach, alpha, slip)
        cbd = self.coefficients(mach, np.full_like(mach, 90.0), np.full_like(mach, 90.0))[:, 0]
        qs = 0.5 * self.rho * speed**2 * a * b * moving
        drag = -(qs * c[:, 0] * ax)[:, None] * nv
        perp = nd - s[:, None] * nv
        pn = np.linalg.norm(perp, axis=1)
        has_lift = (pn > _TINY) & (np.abs(s) > _TINY)
        ny = -np.sign(s)[:, None] * perp / np.where(has_lift, pn, 1.0)[:, None]
        lift = (qs * c[:, 1] * ay * has_lift)[:, None] * ny
        ip = np.hypot(pl, ph)
        ok = has_lift & (ip > _TINY)
        ips = np.where(ok, ip, 1.0)
        chord_dir = (pl[:, None] * nl + ph[:, None] * nh) / ips[:, None]
        chord = np.where(ok, a * b / np.maximum(b * np.abs(pl), a * np.abs(ph)) * ips, 0.0)
        arm = self.cp_sign * (0.5 - c[:, 2]) * chord * ok
        moment = np.cross(arm[:, None] * chord_dir, lift)
        return drag + lift, moment, cbd

    def plate_force(self, vr, R, w, f, ay, added_mass: bool = True):
        """The plate model's rotational lift (thin-airfoil C_R, Helmbold's span factor)
        and added mass (where the model has it and ``added_mass``) on the aerodynamic force
        f: the force whose quotient by the mass is the acceleration less gravity."""
        sc = self.sc
        a, b = sc.chaff.side_a_m, sc.chaff.side_b_m
        nd = R[:, :, 1]
        wg = np.einsum("nij,nj->ni", R, w)
        w_in = wg - _dot(wg, nd)[:, None] * nd
        wn = np.hypot(w[:, 0], w[:, 2])
        spin = (wn > _TINY) & (sc.aero.rotational_lift_cr > 0)
        chord = np.maximum(b * np.abs(w[:, 0]), a * np.abs(w[:, 2])) / np.where(spin, wn, 1.0)
        ar = a * b / np.where(spin, chord, 1.0) ** 2
        span_factor = ar / (2.0 + np.sqrt(ar * ar + 4.0))
        k = ay * span_factor * 0.25 * sc.aero.rotational_lift_cr * self.rho * a * b * chord * spin
        f = f + k[:, None] * np.cross(w_in, vr)
        if added_mass and self.added_mass > 0.0:
            ma, m = self.added_mass, self.mass
            dn = np.cross(wg, nd)
            f = f - ma * (dn * _dot(nd, vr)[:, None] + nd * _dot(dn, vr)[:, None])
            weight = m * np.array([0.0, -G0, 0.0])
            f = f - (ma / (m + ma)) * _dot(nd, f + weight)[:, None] * nd
        return f

    def load(self, v, q, w, ax, ay, air=None, added_mass: bool | None = None):
        """Force (ground; with the plate model, mass x (acceleration - gravity)), moment
        (body), broadside cx' and normal air speed |nd . vr| at attitudes q, rates w, in air
        moving at air (default: the wind). ``added_mass=False`` leaves the added mass out
        of the force (None: as the model has it)."""
        if air is None:
            air = np.asarray(self.sc.atmosphere.wind_m_s, dtype=np.float64)
        if not self.terms.aero:
            return np.zeros_like(v), np.zeros_like(v), np.zeros(len(v)), np.zeros(len(v))
        R = Rotation.from_quat(q).as_matrix()
        f, m_g, cbd = self.aero(v, R, ax, ay, air)
        flow = np.zeros((len(v), 2))
        if self.terms.plate:
            vr = v - air
            f = self.plate_force(vr, R, w, f, ay, added_mass is not False)
            vn = np.abs(_dot(R[:, :, 1], vr)) * self.sc.aero.stream_damping
            flow = np.stack([vn, self.crossflow_friction(vr, R)], -1)
        return f, np.einsum("nji,nj->ni", R, m_g), cbd, flow

    def crossflow_friction(self, vr, R):
        """rho C_f U_t (J + J_perp) of the spin about the normal in the flow along the faces
        (both faces, quadratic shear law with Blasius's C_f at U_t)."""
        sc = self.sc
        if not sc.aero.spin_friction:
            return np.zeros(len(vr))
        a, b = sc.chaff.side_a_m, sc.chaff.side_b_m
        area = a * b
        tangential = vr - _dot(R[:, :, 1], vr)[:, None] * R[:, :, 1]
        ut = np.linalg.norm(tangential, axis=1)
        ok = ut > _TINY
        u_hat = tangential / np.where(ok, ut, 1.0)[:, None]
        across = np.cross(R[:, :, 1], u_hat)  # in-plane, across the flow
        # second moments of the rectangle about the centre: polar, and along `across`
        j_polar = area * (a * a + b * b) / 12.0
        cx, cz = _dot(across, R[:, :, 0]), _dot(across, R[:, :, 2])
        j_across = area * (a * a * cx**2 + b * b * cz**2) / 12.0
        cf = 1.328 / np.sqrt(np.where(ok, ut, 1.0) * np.sqrt(area) / self.nu)
        return np.where(ok, self.rho * cf * ut * (j_polar + j_across), 0.0)


    def rates(self, w, m_b, cbd, flow):
        """dw/dt from the moment (and the gyroscopic term) and the damping rates k_x,
        k_z at w (and, with the plate model, the normal air speed vn): the kernel's
        ``rates``. flow: the normal air speed and the crossflow friction coefficient."""
        sc, I = self.sc, self.inertia
        if self.terms.euler:
            i_eff, gyro = np.broadcast_to(I, w.shape), np.cross(w, I * w) / I
        else:  # scalar J about the rotation axis, eqs. (16)-(18)
            wn, mn = np.linalg.norm(w, axis=1), np.linalg.norm(m_b, axis=1)
            d = np.where((wn > _TINY)[:, None], w / np.maximum(wn, _TINY)[:, None],
                         np.where((mn > _TINY)[:, None], m_b / np.maximum(mn, _TINY)[:, None],
                                  [0.0, 1.0, 0.0]))
            i_eff, gyro = np.repeat(((d * d) @ I)[:, None], 3, axis=1), 0.0
        kd = np.zeros((len(w), 3))  # rates of w_x, w_y, w_z
        vn = flow[:, 0]
        if self.terms.damping:
            u = rate_parameter(w[:, 0], w[:, 2])
            wn = np.hypot(w[:, 0], w[:, 2])
            c = sc.aero.damping_scale * cbd * self.rho
            if self.terms.plate:  # in the free stream: docs/model.md, "The quasi-steady plate model"
                scale = vn + wn * self.half_diag
                xi = np.where(scale > 0, vn / np.where(scale > 0, scale, 1.0), 1.0)
                e = self.stream_rates(np.stack([u, xi], -1))
                c = c * (wn + vn / self.half_diag)
            else:
                grid = np.linspace(0.0, 1.0, len(self.rates_table))
                e = np.stack([np.interp(u, grid, self.rates_table[:, j]) for j in (0, 1)], -1)
                c = c * wn
            kd[:, 0] = c * e[:, 0] / i_eff[:, 0]
            kd[:, 2] = c * e[:, 1] / i_eff[:, 2]
            if self.terms.plate and sc.aero.spin_friction:
                # von Karman's rotating disk of equal area, both faces: C_M = 3.87 / sqrt(Re)
                r = np.sqrt(sc.chaff.side_a_m * sc.chaff.side_b_m / np.pi)
                wy = np.abs(w[:, 1])
                reynolds = np.maximum(wy, _TINY) * r * r / self.nu
                moment = 0.5 * self.rho * wy**2 * r**5 * 3.87 / np.sqrt(reynolds)
                kd[:, 1] = (moment / np.maximum(wy, _TINY) + flow[:, 1]) / i_eff[:, 1]
        return m_b / i_eff - gyro, kd

    def kick(self, w, m_b, hh, cbd, flow):
        """Angular velocity over hh at a fixed attitude (the kernel's ``kick``): the rates
        at the midpoint of a semi-implicit half step, then held over hh, the damping
        integrated exactly (dw/dt = acc - k w: w e^{-k hh} - expm1(-k hh) acc / k)."""
        acc, kd = self.rates(w, m_b, cbd, flow)
        w_mid = (w + 0.5 * hh * acc) / (1.0 + 0.5 * hh * kd)
        acc, kd = self.rates(w_mid, m_b, cbd, flow)
        z = hh * kd
        phi = np.where(z > 0.0, -np.expm1(-z) / np.where(z > 0.0, z, 1.0), 1.0)
        return w * np.exp(-z) + hh * acc * phi

    def packet_step(self, st: CloudState, n: np.ndarray, t: float = 0.0) -> CloudState:
        """One fixed step of ``time.dt_s`` of packets of n foils from time t (the kernel's
        ``packets.packet_step``): Heun's method on the brick's drag and gravity in the air
        at the start and at the Euler predictor of the position, the spin held; no shedding."""
        dt, pk, rho = self.sc.time.dt_s, PacketModel.of(self.sc), self.rho
        mass = n * self.mass
        gravity = np.array([0.0, -G0, 0.0])
        r0 = Rotation.from_quat(st.quat)
        r1 = r0 * Rotation.from_rotvec(st.omega * dt)
        a0 = pk.force(st.vel - self.air(st.pos, t), r0.as_matrix(), n, rho) / mass[:, None] + gravity
        v1 = st.vel + dt * a0
        air1 = self.air(st.pos + dt * st.vel, t + dt)
        a1 = pk.force(v1 - air1, r1.as_matrix(), n, rho) / mass[:, None] + gravity
        v_new = st.vel + 0.5 * dt * (a0 + a1)
        return CloudState(pos=st.pos + 0.5 * dt * (st.vel + v_new), vel=v_new,
                          quat=r1.as_quat(canonical=False), omega=st.omega.copy(),
                          grounded=st.grounded.copy())

    def step(self, st: CloudState, t: float = 0.0) -> CloudState:
        """One fixed step of ``time.dt_s`` from time t, as the kernel's ``advance_one``:
        Heun's method for the translation, the rotation Strang-split in sub-steps whose ends
        are taken at the Euler predictor of the velocity, in the air at the Euler predictor
        of the position (docs/model.md, "Time stepping")."""
        sc = self.sc
        dt, nsub = sc.time.dt_s, sc.rotation.substeps
        h = dt / nsub
        live = st.grounded == 0
        v, q, w = st.vel.copy(), st.quat.copy(), st.omega.copy()
        ax, ay = self.interference(st, t)
        f, m_b, cbd, flow = self.load(v, q, w, ax, ay, self.air(st.pos, t))
        gravity = np.array([0.0, -G0, 0.0])
        a0 = f / self.mass + gravity
        f_sum = 0.5 * f
        for k in range(nsub):
            w = self.kick(w, m_b, 0.5 * h, cbd, flow)
            wn = np.linalg.norm(w, axis=1)
            turn = Rotation.from_rotvec(w * h)
            q_new = (Rotation.from_quat(q) * turn).as_quat(canonical=False)
            q = np.where((wn * h > _TINY)[:, None], q_new, q)
            q /= np.linalg.norm(q, axis=1, keepdims=True)
            air = self.air(st.pos + (k + 1) * h * v, t + (k + 1) * h)
            f, m_b, cbd, flow = self.load(v + (k + 1) * h * a0, q, w, ax, ay, air)
            f_sum += (0.5 if k == nsub - 1 else 1.0) * f
            w = self.kick(w, m_b, 0.5 * h, cbd, flow)
        v_new = v + dt * (f_sum / (nsub * self.mass) + gravity)
        x_new = st.pos + 0.5 * dt * (v + v_new)
        grounded = st.grounded.copy()
        if self.terms.ground:
            hit = live & (x_new[:, 1] <= sc.ground.height_m)
            x_new[hit, 1] = sc.ground.height_m
            v_new[hit] = 0.0
            w[hit] = 0.0
            grounded[hit] = 1
        keep = ~live
        for new, old in ((x_new, st.pos), (v_new, st.vel), (q, st.quat), (w, st.omega)):
            new[keep] = old[keep]
        return CloudState(pos=x_new, vel=v_new, quat=q, omega=w, grounded=grounded)
