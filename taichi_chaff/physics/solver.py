"""Host driver of the Taichi step: builds the fields and the per-step parameters.

Stages of a step (docs/architecture.md, "The step"): when due, the interference factors
of sec. 3.2 (which write ``fields.ax`` and ``fields.ay``), then the dynamics, which reads
the scenario's terms at run time (physics/terms.py); a refresh and the step after it are
one kernel launch.
"""

from __future__ import annotations

import numpy as np

from taichi_chaff import runtime
from taichi_chaff.kernels.dynamics import ChaffFields, capacity
from taichi_chaff.kernels.grid import HashGrid
from taichi_chaff.kernels.interference import (
    BRANCH_PRINTED,
    BRANCH_SMOOTH,
    COMBINE_PRODUCT,
    COMBINE_STRONGEST,
    COMBINE_SUM,
    InterferenceStage,
)
from taichi_chaff.kernels.packets import IN_PACKET
from taichi_chaff.physics.aero import scenario_table
from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.physics.damping import STILL_NODES, STREAM_NODES, rate_table, stream_rate_table
from taichi_chaff.physics.interference import equivalent_radius, reference_area, table_size
from taichi_chaff.physics.launcher import CloudState, carrier_speed
from taichi_chaff.physics.packets import PacketLayout, PacketModel, launch
from taichi_chaff.physics.terms import Terms
from taichi_chaff.physics.wake import WakeModel, air_velocity
from taichi_chaff.scenario.schema import Scenario

G0 = 9.80665  # standard gravity, m/s^2
DT_MIN_SHARE = 1e-6  # adaptive steps are accepted whatever their error below this share of dt_s


def plate_inertia(mass: float, a: float, b: float) -> np.ndarray:
    """Eq. (15): principal moments of a thin a x b plate about x_b, y_b, z_b."""
    return np.array([mass * b * b / 12.0, mass * (a * a + b * b) / 12.0, mass * a * a / 12.0])


def added_mass(rho: float, a: float, b: float) -> tuple[float, float]:
    """Added mass along the normal and added moment of inertia about an in-plane axis of
    an a x b plate, as Lamb's circular disk of equal area (Hydrodynamics, 6th ed., art.
    108 and 109): 8/3 rho R^3 and 16/45 rho R^5 (docs/model.md, "The quasi-steady plate
    model")."""
    r = np.sqrt(a * b / np.pi)
    return 8.0 / 3.0 * rho * r**3, 16.0 / 45.0 * rho * r**5


def damping_rates(sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The strip damping's E tables, (u, 1, 2) in still air (eq. 19) and (u, xi, 2) in the
    free stream: the model's (the quasi-steady plate model's in the free stream), the other
    zeros. The kernels read the model's table but hold both, so that one field set serves
    either model."""
    a, b = sc.chaff.side_a_m, sc.chaff.side_b_m
    if sc.aero.model == "quasi_steady":
        return np.zeros((STILL_NODES, 1, 2)), stream_rate_table(a, b)
    return rate_table(a, b)[:, None, :], np.zeros((*STREAM_NODES, 2))


def model_inertia(sc: Scenario, rho: float) -> np.ndarray:
    """Principal moments the rotation sees: the plate's (eq. 15), plus the added inertia
    about the in-plane axes with the quasi-steady model's added mass."""
    a, b, m = sc.chaff.side_a_m, sc.chaff.side_b_m, sc.chaff.mass_kg
    inertia = plate_inertia(m, a, b)
    if sc.aero.model == "quasi_steady" and sc.aero.added_mass and sc.aero.enabled:
        inertia += np.array([1.0, 0.0, 1.0]) * added_mass(rho, a, b)[1]
    return inertia


class Simulation:
    """N chaffs of one scenario on the Taichi device.

    The device fields are this simulation's alone until ``close`` (or garbage
    collection) gives them back to the runtime's pool for the next simulation of the
    same capacity class (``kernels.dynamics.capacity``), which then skips the compilation.
    The fields hold the class's capacity; the first ``n`` entries are the chaffs.
    """

    def __init__(self, scenario: Scenario, arch: str = "cpu", threads: int | None = None,
                 state: CloudState | None = None, layout: PacketLayout | None = None):
        sc = self.scenario = scenario
        rt = self.rt = runtime.init(arch, sc.numerics.precision, threads)
        self.arch = rt.arch
        self.np_dtype = rt.np_float
        table = scenario_table(sc.aero).device_table()
        damp, stream_damp = damping_rates(sc)
        self.terms = Terms.of(sc)
        interference = self.terms.interference
        self.n = n = sc.chaff.count
        grid_size = table_size(sc.interference, n) if interference else None
        cap = capacity(n)
        grid_cap = max(grid_size, 2 * cap) if interference else None
        key = (cap, table.values.shape[:3], damp.shape[:2], stream_damp.shape[:2], grid_cap,
               self.terms.packets)
        self.fields, self.grid, self.wakes = rt.lend(self, key, lambda: self._make_fields(key))
        if interference:
            self.grid.resize(n, grid_size)
        self.fields.ax.fill(1.0)
        self.fields.ay.fill(1.0)
        self.fields.coef.from_numpy(table.values.astype(self.np_dtype))
        self.fields.damp.from_numpy(damp.astype(self.np_dtype))
        self.fields.stream_damp.from_numpy(stream_damp.astype(self.np_dtype))
        self.time = 0.0
        self.steps = 0
        self.wake = WakeModel.of(sc, carrier_speed(sc)) if self.terms.wake else None
        if state is None:
            state, layout = launch(sc)
        self.set_state(state, layout)
        atm = isa(sc.atmosphere.altitude_m, sc.atmosphere.temperature_offset_k)
        m = sc.chaff.mass_kg
        vec3 = rt.vec3
        plate = self.terms.plate
        m_a = added_mass(atm.density_kg_m3, sc.chaff.side_a_m, sc.chaff.side_b_m)[0]
        self.fields.params[None] = self.fields.Params(
            **self.terms.switches(), n=n, dt=sc.time.dt_s, nsub=sc.rotation.substeps, rho=atm.density_kg_m3,
            sound=atm.sound_speed_m_s, wind=vec3(sc.atmosphere.wind_m_s),
            gravity=vec3(0.0, -G0, 0.0), mass=m, side_a=sc.chaff.side_a_m,
            side_b=sc.chaff.side_b_m,
            inertia=vec3(model_inertia(sc, atm.density_kg_m3)),
            cp_sign=1.0 if sc.aero.cp_arm == "physical" else -1.0,
            damping_scale=sc.aero.damping_scale,
            ground_h=sc.ground.height_m, tab_origin=vec3(table.origin), tab_step=vec3(table.step),
            rtol=sc.time.rtol or 0.0, dt_max=sc.time.dt_max_s, dt_min=DT_MIN_SHARE * sc.time.dt_s,
            rate_length=np.sqrt(sc.chaff.side_a_m * sc.chaff.side_b_m),
            added_mass=m_a if plate and sc.aero.added_mass else 0.0,
            cr=sc.aero.rotational_lift_cr if plate else 0.0,
            half_diag=0.5 * np.hypot(sc.chaff.side_a_m, sc.chaff.side_b_m),
            nu=atm.kinematic_viscosity_m2_s,
            spin_friction=1.0 if plate and sc.aero.spin_friction else 0.0,
            stream_damping=1.0 if plate and sc.aero.stream_damping else 0.0,
            **self._wake_params(), **self._packet_params(),
        )
        # The factors are refreshed every step before `dense_steps`, then every `every` steps.
        self.every = sc.interference.every_steps
        self.dense_steps = int(np.ceil(sc.interference.every_step_until_s / sc.time.dt_s - 1e-9))
        self.interference = interference
        self.wake_args = ()
        if interference:
            self._set_interference()
        f = self.fields.pos.snode.ptr  # Taichi's cache keys hold the fields' ids
        self.first = rt.first_launch("step", (key, self.terms.adaptive, self.wake_args[1:], f.id,
                                              f.get_snode_tree_id()))

    def _make_fields(self, key):
        cap, coef_shape, damp_shape, stream_damp_shape, grid_cap, packets = key
        fields = ChaffFields(self.rt, cap, coef_shape, damp_shape, stream_damp_shape, packets)
        if not grid_cap:
            return fields, None, None
        grid = HashGrid(cap, grid_cap, self.rt.float, capacity=cap, table_capacity=grid_cap)
        return fields, grid, InterferenceStage(self.rt, fields, grid)

    def write(self, field, values: np.ndarray) -> None:
        """The chaffs' values into a device field of the capacity, the entries beyond them zero."""
        full = np.zeros(field.shape + values.shape[1:], dtype=values.dtype)
        full[:len(values)] = values
        field.from_numpy(full)

    def read(self, name: str) -> np.ndarray:
        """The chaffs' values of the device field ``name`` (``kernels.dynamics.ChaffFields``)."""
        return getattr(self.fields, name).to_numpy()[:self.n].copy()  # not a view: the rest is freed

    def close(self) -> None:
        """Give the device fields back to the runtime's pool; the simulation is unusable after."""
        self.rt.give_back(self)
        self.fields = self.grid = self.wakes = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _set_interference(self) -> None:
        cfg, sc = self.scenario.interference, self.scenario
        radius = equivalent_radius(sc.chaff.side_a_m, sc.chaff.side_b_m)
        cutoff = cfg.cutoff_radii * radius
        w = self.wakes
        w.params[None] = w.Params(radius=radius, cutoff=cutoff, s_ref=reference_area(cfg, radius),
                                  k_lift=cfg.lift_ratio, min_factor=cfg.min_factor,
                                  zero_below=cfg.zero_below)
        branch = BRANCH_PRINTED if cfg.distance_branch == "printed" else BRANCH_SMOOTH
        combine = {"strongest": COMBINE_STRONGEST, "sum": COMBINE_SUM,
                   "product": COMBINE_PRODUCT}[cfg.combine]
        self.wake_args = (1.0 / cutoff, branch, combine)  # the grid's cell is the cutoff
        # ... and, while the cloud is dense, about 2 R (the radius of the cylinder the
        # wakes come from) along the axis nearest the launch stack, the line the dense
        # phase's foils lie on (docs/performance.md, "The dense phase")
        stack_axis = int(np.argmax(np.abs(sc.launcher.direction)))
        self.wakes.set_stack(stack_axis, int(cfg.cutoff_radii // 2))

    def _wake_params(self) -> dict:
        w, vec3 = self.wake, self.rt.vec3
        if w is None:
            return dict(wake_c0=vec3(0.0), wake_e=vec3(1.0, 0.0, 0.0), wake_speed=0.0, wake_k=1.0,
                        wake_r0sq=0.0, wake_s0=0.0)
        return dict(wake_c0=vec3(w.origin), wake_e=vec3(w.direction), wake_speed=w.speed,
                    wake_k=w.k, wake_r0sq=w.r0sq, wake_s0=w.s0)

    def _packet_params(self) -> dict:
        sc = self.scenario
        if not self.terms.packets:
            return dict(pk_pitch=0.0, pk_cd_end=0.0, pk_cd_side=0.0, pk_shed=0.0)
        m = PacketModel.of(sc)
        return dict(pk_pitch=m.pitch, pk_cd_end=m.cd_end, pk_cd_side=m.cd_side, pk_shed=m.shed)

    def refresh(self) -> None:
        """Refresh the interference factors now, from the current state."""
        if self.interference:
            with self.first.launch("refresh"):
                self.wakes.refresh(*self.wake_args)

    def _refresh_step(self, k: int) -> None:
        self.wakes.refresh_step(*self.wake_args, k, self.terms.adaptive)

    def set_state(self, st: CloudState, layout: PacketLayout | None = None) -> None:
        """Load a cloud state; with packets, in the packets of ``layout`` (None: every
        foil flies free)."""
        f, d, put = self.fields, self.np_dtype, self.write
        put(f.pos, st.pos.astype(d))
        put(f.vel, st.vel.astype(d))
        put(f.quat, st.quat.astype(d))
        put(f.omega, st.omega.astype(d))
        put(f.grounded, st.grounded.astype(np.int32))
        put(f.normal, st.triad()[:, :, 1].astype(d))
        put(f.air, air_velocity(self.scenario.atmosphere.wind_m_s, self.wake, st.pos, self.time).astype(d))
        f.h.fill(self.scenario.time.dt_s)  # the first trial step of the adaptive stepping
        f.accepted.fill(0)
        f.rejected.fill(0)
        if self.terms.packets:
            self._set_packets(st, layout)

    def _set_packets(self, st: CloudState, lay: PacketLayout | None) -> None:
        f, n = self.fields, len(st.pos)
        if lay is None:
            lay = PacketLayout(owner=np.arange(n, dtype=np.int32), rank=np.zeros(n, np.int32),
                               size=np.ones(n, np.int32))
        put = self.write
        put(f.owner, lay.owner)
        put(f.rank, lay.rank)
        put(f.size, lay.size)
        put(f.count, np.where(lay.rank == 0, lay.size, 0).astype(np.int32))
        f.shed.fill(0.0)
        f.faces.fill(0)
        packed = (lay.rank > 0) & (st.grounded == 0)
        put(f.grounded, np.where(packed, IN_PACKET, st.grounded).astype(np.int32))

    def state(self) -> CloudState:
        grounded = self.read("grounded")
        if self.terms.packets:  # a foil in a packet flies with it
            grounded = (grounded == 1).astype(np.int32)
        return CloudState(pos=self.read("pos"), vel=self.read("vel"), quat=self.read("quat"),
                          omega=self.read("omega"), grounded=grounded)

    def packed(self) -> int:
        """Foils still in packets, their leaders included (0 without packets)."""
        if not self.terms.packets:
            return 0
        count = self.read("count")
        return int(np.sum(count[count > 1]))

    def step_counts(self) -> tuple[int, int]:
        """Steps accepted and rejected over all chaffs since ``set_state``; with fixed steps,
        (0, 0)."""
        return int(self.read("accepted").sum()), int(self.read("rejected").sum())

    def advance(self, nsteps: int = 1) -> None:
        """Advance by ``nsteps`` steps of ``time.dt_s``; adaptive, each chaff spans the time
        between two synchronisation points (interference refreshes, the given span's end) in
        steps of its own."""
        done = 0
        while done < nsteps:
            k, refresh = nsteps - done, False
            if self.interference:
                dense = self.steps < self.dense_steps
                k = 1 if dense else min(k, self.every - self.steps % self.every)
                refresh = dense or self.steps % self.every == 0
            if self.wake is not None:
                self.fields.clock[None] = self.steps * self.scenario.time.dt_s
            if refresh:
                with self.first.launch("refresh_step"):
                    self._refresh_step(k)
            else:
                with self.first.launch("step"):
                    self.fields.step(k, self.terms.adaptive)
            done += k
            self.steps += k
        self.time = self.steps * self.scenario.time.dt_s
