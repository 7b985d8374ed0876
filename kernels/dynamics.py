"""Device side of the chaff motion model: the chaffs' fields (SoA), their parameters and
the air they move in, in ``ChaffFields``, which gains its aerodynamics
(kernels/aerodynamics.py), the plate model's terms (kernels/plate.py) and the step
(kernels/integrator.py) from the classes there."""

import taichi as ti

from taichi_chaff.kernels.aerodynamics import Aerodynamics
from taichi_chaff.kernels.integrator import Integrator
from taichi_chaff.kernels.plate import PlateTerms

LN2 = 0.6931471805599453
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



@ti.data_oriented
class ChaffFields(Aerodynamics, PlateTerms, Integrator):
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
