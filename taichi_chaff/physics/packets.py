"""Launch packets, host side: the stack's layout into packets, the packed launch state and
the NumPy forms of the packet's drag and shedding rate (the oracle of kernels/packets.py).

A packet of n foils stacked at pitch d_s (``launcher.stack_spacing_m``) is a brick of
a x b x n d_s and mass n m. Its drag follows the crossflow principle on each body axis
(Hoerner, Fluid-Dynamic Drag, 1965, ch. 3): F = -q sum_k A_k C_k u_k |u_k| e_k. A face
sheds unless the flow meets it from the front; the outer foil of an exposed face, of mass
m and area A under the suction dp = |C_p| q, moves the release distance d in
t = sqrt(2 d m / (A dp)), after which it is free and the next foil is exposed: one foil
per exposed face every t (docs/model.md, "Packets").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from taichi_chaff.physics.launcher import CloudState, initial_cloud, tube_rotation
from taichi_chaff.scenario.schema import Scenario


@dataclass(frozen=True)
class PacketModel:
    mass: float  # of one foil, kg
    side_a: float
    side_b: float
    pitch: float  # foils' spacing in the stack, m
    cd_end: float
    cd_side: float
    shed: float  # rate per exposed face over sqrt(q): sqrt(A |C_p| / (2 d m)), 1/(s sqrt(Pa))

    @classmethod
    def of(cls, sc: Scenario) -> PacketModel:
        c, pk = sc.chaff, sc.packets
        area = c.side_a_m * c.side_b_m
        distance = pk.release_chords * math.sqrt(area)
        return cls(mass=c.mass_kg, side_a=c.side_a_m, side_b=c.side_b_m,
                   pitch=sc.launcher.stack_spacing_m, cd_end=pk.cd_end, cd_side=pk.cd_side,
                   shed=math.sqrt(area * abs(pk.face_cp) / (2.0 * distance * c.mass_kg)))

    def force(self, vr: np.ndarray, R: np.ndarray, n, rho: float) -> np.ndarray:
        """(N, 3) drag of bricks of n foils at relative air velocities vr, attitudes R."""
        speed = np.linalg.norm(vr, axis=-1)
        u = np.einsum("nji,nj->ni", R, vr / np.maximum(speed, 1e-300)[:, None])
        length = np.asarray(n) * self.pitch
        area = np.stack([length * self.side_b, np.full_like(length, self.side_a * self.side_b, float),
                         self.side_a * length], -1)
        cd = np.array([self.cd_side, self.cd_end, self.cd_side])
        f_body = -0.5 * rho * speed[:, None] ** 2 * area * cd * u * np.abs(u)
        return np.einsum("nij,nj->ni", R, f_body)

    def shed_rate(self, vr: np.ndarray, nd: np.ndarray, rho: float) -> np.ndarray:
        """Foils per second shed by packets at relative air velocities vr, normals nd."""
        s = np.einsum("ij,ij->i", nd, vr)
        faces = (s <= 0.0).astype(float) + (s >= 0.0)
        return faces * self.shed * np.sqrt(0.5 * rho * np.einsum("ij,ij->i", vr, vr))


@dataclass(frozen=True)
class PacketLayout:
    """Which packet each foil is in: ``owner`` (the leader's index, its own for a leader),
    ``rank`` (0 for a leader, else the place in the release order, 1 first) and ``size``
    (foils of a leader's packet at launch, 1 for the others)."""

    owner: np.ndarray
    rank: np.ndarray
    size: np.ndarray

    @property
    def leaders(self) -> np.ndarray:
        return np.flatnonzero(self.rank == 0)


def layout(n: int, per_packet: int | None) -> PacketLayout:
    """Packets of consecutive foils of the stack, ``per_packet`` each (the last takes the
    rest; None: one packet); each led by its middle foil, the outer foils released first."""
    per = n if per_packet is None else min(per_packet, n)
    owner, rank, size = np.empty(n, np.int32), np.empty(n, np.int32), np.ones(n, np.int32)
    starts = list(range(0, n, per))
    if len(starts) > 1 and n - starts[-1] < 2:  # no packet of one foil
        starts.pop()
    for lo, hi in zip(starts, [*starts[1:], n]):
        idx = np.arange(lo, hi)
        lead = lo + (hi - lo) // 2
        order = idx[np.argsort(-np.abs(idx - lead), kind="stable")]  # outermost first
        owner[idx], size[lead] = lead, hi - lo
        rank[order] = np.r_[1:hi - lo, 0] if hi - lo > 1 else 0
    return PacketLayout(owner=owner, rank=rank, size=size)


def packed_cloud(sc: Scenario) -> tuple[CloudState, PacketLayout]:
    """The launch state with the foils in packets: every foil of a packet at its leader's
    position, velocity and spin (drawn as ``initial_cloud`` draws them), lying flat in
    the stack (the normal along the tube) at an angle about it drawn per packet."""
    st = initial_cloud(sc)
    lay = layout(sc.chaff.count, sc.packets.foils_per_packet)
    leaders = lay.leaders
    rng = np.random.Generator(np.random.Philox(key=[sc.seed, 1]))  # apart from the launcher's
    turn = Rotation.from_rotvec(np.outer(rng.uniform(0.0, 2.0 * np.pi, len(leaders)), [0.0, 1.0, 0.0]))
    quat = st.quat.copy()
    quat[leaders] = (tube_rotation(sc.launcher.direction) * turn).as_quat()
    o = lay.owner
    return CloudState(pos=st.pos[o], vel=st.vel[o], quat=quat[o], omega=st.omega[o],
                      grounded=st.grounded), lay


def launch(sc: Scenario) -> tuple[CloudState, PacketLayout | None]:
    """The launch state and, with packets, its packets."""
    if sc.packets.enabled and sc.aero.enabled:
        return packed_cloud(sc)
    return initial_cloud(sc), None
