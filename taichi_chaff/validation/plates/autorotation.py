"""Comparison 2 of the plates (docs/plates.md): autorotation.

A plate pinned at its centre in a uniform wind, free to turn about its span axis only,
against Smith, J. Fluid Mech. 50 (1971) 513-534 (report AD0710288, 1970): mean lift 2.20,
mean drag 1.60 and ``omega c / (2 V)`` approaching 0.35 at Re = 240 000. Only the rotation
is integrated, with the moment and the rates of the NumPy reference step
(``physics.reference``); the mean torque on a plate driven at a constant rate says whether
the flow can sustain the rotation at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.physics.launcher import triad_from_angles
from taichi_chaff.physics.reference import ReferenceStep
from taichi_chaff.scenario.schema import Scenario
from taichi_chaff.validation.plates.rig import base_scenario

# Smith, "Autorotating wings: an experimental investigation", report AD0710288 (1970),
# abstract; J. Fluid Mech. 50 (1971) 513-534.
SMITH_RE = 240_000.0
SMITH_CL_MEAN, SMITH_CL_MAX = 2.20, 4.50
SMITH_CD_MEAN, SMITH_CD_MAX = 1.60, 4.30
SMITH_RATE = 0.35  # omega c / (2 V), the asymptotic limit


@dataclass
class Autorotation:
    """A pinned plate in a uniform wind (its span axis across the wind)."""

    model: str
    speed_m_s: float
    reynolds: float
    chord_m: float
    rate0: float  # omega c / (2 V) at the start
    rate_end: float  # omega c / (2 V) averaged over the last tenth of the run
    cl_mean: float  # over the last tenth
    cd_mean: float
    turns: float  # revolutions made
    turns_last_tenth: float  # revolutions made over the last tenth of the run
    alpha_end_deg: float
    # Plate driven at constant rates: the mean torque coefficient over a revolution
    driven_rates: list[float] = field(default_factory=list)
    driven_cm: list[float] = field(default_factory=list)  # mean M / (q S c), + drives
    driven_cl: list[float] = field(default_factory=list)
    driven_cd: list[float] = field(default_factory=list)
    lift_moment_work: float = 0.0  # mean lift moment over a turn at rest / (q S c)
    series_flow_times: list[float] = field(default_factory=list)  # the free run, subsampled
    series_rate: list[float] = field(default_factory=list)


_SPAN = np.array([0.0, 0.0, 1.0])  # the pin lets the plate turn about body z only


def _plate_quat(theta) -> np.ndarray:
    """Attitudes at pitch angles theta (rad) about the span axis nh = z (eqs. 3-5)."""
    theta = np.atleast_1d(np.asarray(theta, float))
    z = np.zeros_like(theta)
    return Rotation.from_matrix(triad_from_angles(theta, z, z)).as_quat()


def _pinned_load(ref: ReferenceStep, v: np.ndarray, q: np.ndarray, w: np.ndarray):
    """Force (ground) on the pinned plate, its moment about the span axis (body; the pin
    takes the rest), broadside cx' and normal air speed, from the model's ``load``.

    ``load`` returns, with added mass, the force of a free plate (the share of the added
    mass that its normal acceleration carries taken out); the pin holds the plate's
    centre, so the force here is the aerodynamic one without that share: the model's
    force with the added mass off, plus the added-mass force of the turning plate at a
    fixed translation, ``-m_a d(n (n . v_r))/dt`` (Kirchhoff's impulse; docs/model.md,
    "The quasi-steady plate model"), which averages to zero over a revolution at a
    constant rate.
    """
    ones = np.ones(len(q))
    ma = ref.added_mass
    with np.errstate(divide="ignore", invalid="ignore"):  # masked lanes at alpha 0 or 90 deg
        f, m_b, cbd, vn = ref.load(v, q, w, ones, ones, added_mass=False)
        if ma > 0.0:
            R = Rotation.from_quat(q).as_matrix()
            nd = R[:, :, 1]
            dn = np.cross(np.einsum("nij,nj->ni", R, w), nd)
            f = f - ma * (dn * np.einsum("ij,ij->i", nd, v)[:, None]
                          + nd * np.einsum("ij,ij->i", dn, v)[:, None])
    return f, m_b * _SPAN, cbd, vn


def _coefficients(f: np.ndarray, speed: float, ref: ReferenceStep, spin: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Lift and drag coefficients of forces f (n, 3) on a plate moving at -x through still
    air (the wind it sees blows along +x) and turning about +z with the sign of ``spin``.
    Drag is along the wind; lift across it in the sense of the Magnus force of that spin,
    wind x omega, the sense of the lift of Smith's autorotating wings."""
    sc = ref.sc
    qs = 0.5 * ref.rho * speed**2 * sc.chaff.side_a_m * sc.chaff.side_b_m
    sense = -1.0 if spin >= 0 else 1.0  # x cross (+z) = -y
    return sense * f[:, 1] / qs, f[:, 0] / qs


def pinned_step(ref: ReferenceStep, v, q, w, h):
    """One step of the pinned rotation, as the kernel's sub-step: the model's half kick at
    a fixed attitude, the exact turn about omega, a second half kick (docs/model.md,
    "Time stepping"). Returns the force at the end, the attitude and the rate."""
    _, m_b, cbd, vn = _pinned_load(ref, v, q, w)
    w = ref.kick(w, m_b, 0.5 * h, cbd, vn) * _SPAN
    q = (Rotation.from_quat(q) * Rotation.from_rotvec(w * h)).as_quat()
    f, m_b, cbd, vn = _pinned_load(ref, v, q, w)
    w = ref.kick(w, m_b, 0.5 * h, cbd, vn) * _SPAN
    return f, q, w


def smith_speed(sc: Scenario, reynolds: float = SMITH_RE) -> float:
    """The air speed that gives ``reynolds`` on the plate's chord across its span axis nh
    (side a, 25 mm), in the scenario's atmosphere."""
    atm = isa(sc.atmosphere.altitude_m, sc.atmosphere.temperature_offset_k)
    return reynolds * atm.kinematic_viscosity_m2_s / sc.chaff.side_a_m


def autorotation(model: str, aero: dict, rate0: float = SMITH_RATE, reynolds: float = SMITH_RE,
                 flow_times: float = 200.0, step: float = 0.05, theta0_deg: float = 45.0,
                 driven_rates=(0.05, 0.1, 0.2, 0.35, 0.5, 0.8)) -> Autorotation:
    """Integrate the pinned plate for ``flow_times`` c / V from ``rate0`` = omega c / (2 V),
    in steps of ``step`` c / V; then turn it at each of ``driven_rates``.

    The speed is the one that gives Smith's Reynolds number on the 25 mm chord (the span
    axis is the 30 mm side nh); the coefficient table is Mach-independent as shipped.
    """
    sc = base_scenario(aero, chaff={"count": 1})
    ref = ReferenceStep(sc)
    chord = sc.chaff.side_a_m
    speed = smith_speed(sc, reynolds)
    v = np.array([[-speed, 0.0, 0.0]])
    q = _plate_quat(math.radians(theta0_deg))
    w = np.array([[0.0, 0.0, 2.0 * rate0 * speed / chord]])
    h = step * chord / speed
    nsteps = int(round(flow_times / step))
    rates, cls, cds = np.empty(nsteps), np.empty(nsteps), np.empty(nsteps)
    for k in range(nsteps):
        f, q, w = pinned_step(ref, v, q, w, h)
        rates[k] = w[0, 2] * chord / (2.0 * speed)
        cl, cd = _coefficients(f, speed, ref, rate0)
        cls[k], cds[k] = cl[0], cd[0]
    tail = slice(int(0.9 * nsteps), None)
    nd = Rotation.from_quat(q).as_matrix()[0, :, 1]
    out = Autorotation(model=model, speed_m_s=speed, reynolds=reynolds, chord_m=chord, rate0=rate0,
                       rate_end=float(np.mean(rates[tail])), cl_mean=float(np.mean(cls[tail])),
                       cd_mean=float(np.mean(cds[tail])),
                       turns=float(np.sum(rates) * 2.0 * step / (2 * math.pi)),
                       turns_last_tenth=float(np.sum(rates[tail]) * 2.0 * step / (2 * math.pi)),
                       alpha_end_deg=math.degrees(math.asin(min(1.0, abs(nd[0])))),
                       lift_moment_work=lift_moment_work(ref, speed))
    every = max(1, nsteps // 400)
    out.series_flow_times = [float((k + 1) * step) for k in range(0, nsteps, every)]
    out.series_rate = [float(x) for x in rates[::every]]
    for r in driven_rates:
        cm, cl, cd = driven(ref, speed, r)
        out.driven_rates.append(float(r))
        out.driven_cm.append(cm)
        out.driven_cl.append(cl)
        out.driven_cd.append(cd)
    return out


def _revolution(ref: ReferenceStep, speed: float, rate: float, n: int):
    """n attitudes over a revolution, the flow along +x, the rate omega c / (2 V)."""
    chord = ref.sc.chaff.side_a_m
    q = _plate_quat(np.linspace(0.0, 2 * np.pi, n, endpoint=False))
    v = np.tile([-speed, 0.0, 0.0], (n, 1))
    w = np.tile([0.0, 0.0, 2.0 * rate * speed / chord], (n, 1))
    return v, q, w


def driven(ref: ReferenceStep, speed: float, rate: float, n: int = 720) -> tuple[float, float, float]:
    """Mean torque, lift and drag coefficients over a revolution of a plate turned at the
    constant rate omega c / (2 V) = ``rate``; a positive torque is the flow driving the
    rotation. The torque is the model's moment about the span axis: lift moment less
    damping, i.e. the model's angular acceleration times its moment of inertia about that
    axis (the plate's, with the added inertia where the model has it)."""
    sc = ref.sc
    v, q, w = _revolution(ref, speed, rate, n)
    f, m_b, cbd, vn = _pinned_load(ref, v, q, w)
    cl, cd = _coefficients(f, speed, ref, rate)
    acc, kd = ref.rates(w, m_b, cbd, vn)
    torque = ref.inertia[2] * (acc[:, 2] - kd[:, -1] * w[:, 2])  # kd's last column: about z
    qsc = 0.5 * ref.rho * speed**2 * sc.chaff.side_a_m * sc.chaff.side_b_m * sc.chaff.side_a_m
    return (float(np.mean(torque) * math.copysign(1.0, rate) / qsc), float(np.mean(cl)),
            float(np.mean(cd)))


def lift_moment_work(ref: ReferenceStep, speed: float, n: int = 1440) -> float:
    """Mean of the model's moment at rest (omega = 0, so no damping) over a full turn, over
    q S c: the work it does per turn over 2 pi q S c. Zero when the moment depends on the
    attitude alone: it is then the gradient of a periodic potential and feeds no rotation."""
    sc = ref.sc
    v, q, w = _revolution(ref, speed, 0.0, n)
    _, m_b, _, _ = _pinned_load(ref, v, q, w)
    qsc = 0.5 * ref.rho * speed**2 * sc.chaff.side_a_m * sc.chaff.side_b_m * sc.chaff.side_a_m
    return float(np.mean(m_b[:, 2]) / qsc)

