"""``taichi-chaff validate --plates``: one plate at a time against published experiments.

Three comparisons (docs/plates.md gives the setups, the sources and the figures):

1. **Free fall in still air.** A few foils released at rest with small pitch
   perturbations; the regime (steady descent, fluttering, tumbling, chaotic) is read from
   the attitude time series, with the mean descent speed and the glide angle, over a sweep
   of the dimensionless moment of inertia ``I* = rho_s h / (rho_f l)`` (Andersen,
   Pesavento & Wang, J. Fluid Mech. 541, 2005). The flutter-to-tumble transition is
   compared with Belmonte, Eisenberg & Moses, Phys. Rev. Lett. 81, 345 (1998):
   ``Fr_c = 0.67 +- 0.05``; the schema's foil's descent speed with its broadside terminal
   speed ``sqrt(2 m g / (rho S C_N))``.
2. **Autorotation.** A plate pinned at its centre in a uniform wind, free to turn about
   its span axis only, against Smith, J. Fluid Mech. 50 (1971) 513-534 (report
   AD0710288, 1970): mean lift 2.20, mean drag 1.60 and ``omega c / (2 V)`` approaching
   0.35 at Re = 240 000. Only the rotation is integrated, with the moment and the rates
   of the NumPy reference step (``physics.reference``); the mean torque on a plate driven
   at a constant rate says whether the flow can sustain the rotation at all.
3. **Release at Mach 0.7.** One foil released at the sled's conditions: the path length
   relative to the air until its airspeed falls to 10 %, and how long its edge-on flight
   (``alpha < 10 deg``) lasts, over a sweep of the initial pitch.

Every comparison takes the aerodynamic settings as a dict of ``aero`` options, so each
model or preset of the schema plugs in as one entry of ``models()``.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from taichi_chaff.outdir import check_output_dir  # noqa: E402
from taichi_chaff.physics.aero import scenario_table  # noqa: E402
from taichi_chaff.physics.atmosphere import isa  # noqa: E402
from taichi_chaff.physics.launcher import CloudState, triad_from_angles  # noqa: E402
from taichi_chaff.physics.reference import ReferenceStep  # noqa: E402
from taichi_chaff.physics.solver import G0, Simulation  # noqa: E402
from taichi_chaff.progress import Display  # noqa: E402
from taichi_chaff.scenario.load import default_scenario_path, load_scenario  # noqa: E402
from taichi_chaff.scenario.schema import Aero, Scenario  # noqa: E402

# --- Published values (docs/plates.md, "Sources") ----------------------------------------
# Belmonte, Eisenberg & Moses, PRL 81, 345 (1998), abstract: "The transition from flutter
# to tumble occurs at Fr_c = 0.67 +- 0.05", Fr "being the ratio of characteristic times
# for downward motion and pendular oscillations".
BELMONTE_FR_C = 0.67
BELMONTE_FR_C_ERR = 0.05
# Smith, "Autorotating wings: an experimental investigation", report AD0710288 (1970),
# abstract; J. Fluid Mech. 50 (1971) 513-534.
SMITH_RE = 240_000.0
SMITH_CL_MEAN, SMITH_CL_MAX = 2.20, 4.50
SMITH_CD_MEAN, SMITH_CD_MAX = 1.60, 4.30
SMITH_RATE = 0.35  # omega c / (2 V), the asymptotic limit

EDGE_ON_DEG = 10.0  # comparison 3: edge-on flight is alpha below this
SPEED_FRACTION = 0.10  # comparison 3: flight ends when the airspeed falls to this share

# --- The models under test ---------------------------------------------------------------
# The settings each entry stands for, as `aero` options: the presets of docs/model.md
# ("Presets"), the physical preset with the strip damping in the free stream, and the
# schema's defaults.
_LABELS = {
    "paper": "paper preset (arm reversed, damping x3000)",
    "physical": "physical preset (quasi-steady plate model)",
    "physical_stream": "physical preset with the strip damping in the free stream",
    "default": "paper's equations, physical arm, damping x1 (schema default)",
}


def models() -> dict[str, dict]:
    """The aero settings compared, by name: ``paper`` (the calibration of the shipped
    scenarios), ``physical`` (the quasi-steady plate model), ``physical_stream`` (the same
    with ``stream_damping``, where the schema has it) and ``default`` (the schema's
    defaults: the paper's equations with the physical arm and the strip damping as
    printed)."""
    presets = getattr(Aero, "PRESETS", {}) if "preset" in Aero.model_fields else {}
    out = {}
    if "paper" in presets:
        out["paper"] = {"preset": "paper"}
    else:  # the options of the calibration (docs/validation.md)
        out["paper"] = {"cp_arm": "reversed", "damping_scale": 3000.0}
    if "physical" in presets:
        out["physical"] = {"preset": "physical"}
        if "stream_damping" in Aero.model_fields and not presets["physical"].get(
                "stream_damping", Aero.model_fields["stream_damping"].default):
            out["physical_stream"] = {"preset": "physical", "stream_damping": True}
    out["default"] = {}
    return out


def label(name: str) -> str:
    return _LABELS.get(name, name)


def _base(aero: dict, chaff: dict | None = None, extra: dict | None = None) -> Scenario:
    """The embedded sled scenario with ``aero`` over its aero section (its own calibrated
    options removed first, so that an empty dict means the schema's defaults), isolated
    foils (no interference), no ground, no cameras, no uncertainty inputs."""
    sc = load_scenario(default_scenario_path())
    data = sc.model_dump(mode="json")
    base_aero = {k: data["aero"][k] for k in ("enabled", "table", "damping")}
    data["aero"] = {**base_aero, **aero}
    if chaff:
        data["chaff"].update(chaff)
    data["interference"]["enabled"] = False
    data["ground"]["enabled"] = False
    data["cameras"] = []
    data["uncertainty"] = []
    for key, value in (extra or {}).items():
        data[key].update(value)
    return Scenario.model_validate(data)


def _states(pitch_deg, pos=None, vel=None, spin: float = 0.0) -> CloudState:
    """Foils with the given pitch (rotation about the ground's z axis, eqs. 3-5, track and
    roll zero: the span axis nh stays along z), at rest unless ``vel``, turning at ``spin``
    (rad/s) about nh."""
    pitch = np.radians(np.asarray(pitch_deg, float))
    n = len(pitch)
    tri = triad_from_angles(pitch, np.zeros(n), np.zeros(n))
    pos = np.c_[np.arange(n) * 10.0, np.zeros(n), np.zeros(n)] if pos is None else pos
    vel = np.zeros((n, 3)) if vel is None else np.broadcast_to(vel, (n, 3)).copy()
    return CloudState(pos=pos, vel=vel, quat=Rotation.from_matrix(tri).as_quat(),
                      omega=np.tile([0.0, 0.0, spin], (n, 1)), grounded=np.zeros(n, np.int32))


def broadside_cn(sc: Scenario, mach: float = 0.1) -> float:
    """C_N of the broadside plate (alpha 90 deg, where cx' is the whole normal force): the
    table's cx' there. The table's Mach axis starts at 0.1; below it lookups are clamped."""
    cx, _, _ = scenario_table(sc.aero).lookup(mach, 90.0, 90.0)
    return float(cx)


def terminal_speed(sc: Scenario) -> float:
    """Broadside terminal speed sqrt(2 m g / (rho S C_N)) of the scenario's foil."""
    c = sc.chaff
    rho = isa(sc.atmosphere.altitude_m, sc.atmosphere.temperature_offset_k).density_kg_m3
    return math.sqrt(2.0 * c.mass_kg * G0 / (rho * c.side_a_m * c.side_b_m * broadside_cn(sc)))


def inertia_ratio(sc: Scenario, chord: float) -> float:
    """I* = rho_s h / (rho_f l) (Andersen, Pesavento & Wang 2005) for the chord ``l``."""
    rho = isa(sc.atmosphere.altitude_m, sc.atmosphere.temperature_offset_k).density_kg_m3
    return sc.chaff.density_kg_m3 * sc.chaff.thickness_m / (rho * chord)


def froude(descent_speed: float, chord: float) -> float:
    """Fr = U / sqrt(g l): the pendulum time sqrt(l / g) over the time l / U the plate
    takes to fall its own chord at its mean descent speed U (docs/plates.md, "Froude
    number")."""
    return descent_speed / math.sqrt(G0 * chord)


# --- Comparison 1: free fall -------------------------------------------------------------
FREE_FALL_PITCH_DEG = (2.0, 4.0, 6.0, 8.0, 10.0)  # small perturbations of the flat plate


@dataclass
class Track:
    """Recorded motion of n foils at times t (k,)."""

    t: np.ndarray  # (k,)
    pos: np.ndarray  # (k, n, 3)
    vel: np.ndarray  # (k, n, 3)
    quat: np.ndarray  # (k, n, 4)

    def triads(self) -> np.ndarray:
        k, n = self.quat.shape[:2]
        return Rotation.from_quat(self.quat.reshape(-1, 4)).as_matrix().reshape(k, n, 3, 3)


def record(sim: Simulation, times: np.ndarray) -> Track:
    """Advance ``sim`` through ``times`` (multiples of its ``time.dt_s``, increasing) and
    keep the state at each."""
    dt = sim.scenario.time.dt_s
    steps = np.rint(np.asarray(times) / dt).astype(int)
    pos, vel, quat = [], [], []
    for s in steps:
        sim.advance(int(s) - sim.steps)
        st = sim.state()
        if not (np.isfinite(st.vel).all() and np.isfinite(st.quat).all()):
            raise FloatingPointError(f"non-finite plate state at t = {sim.time:.4f} s")
        pos.append(st.pos)
        vel.append(st.vel)
        quat.append(st.quat)
    return Track(t=steps * dt, pos=np.array(pos), vel=np.array(vel), quat=np.array(quat))


def rotation_angle(track: Track) -> tuple[np.ndarray, np.ndarray]:
    """(psi (k, n), axis (n,)): each foil's accumulated rotation (rad) about the body
    in-plane axis it turns about most (0: x_b, 2: z_b), summed from the rotation between
    consecutive samples (exact for rotation about a body axis fixed in space)."""
    k, n = track.quat.shape[:2]
    r = Rotation.from_quat(track.quat.reshape(-1, 4))
    q = r.as_quat().reshape(k, n, 4)
    inc = (Rotation.from_quat(q[:-1].reshape(-1, 4)).inv()
           * Rotation.from_quat(q[1:].reshape(-1, 4))).as_rotvec().reshape(k - 1, n, 3)
    axis = np.where(np.sum(inc[..., 0] ** 2, 0) > np.sum(inc[..., 2] ** 2, 0), 0, 2)
    d = np.take_along_axis(inc, axis[None, :, None], 2)[..., 0]
    return np.vstack([np.zeros(n), np.cumsum(d, 0)]), axis


@dataclass
class Regime:
    """The regime of one foil over the analysis window and what it is read from."""

    regime: str  # steady | fluttering | tumbling | chaotic | unsettled
    amplitude_deg: float  # max - min of the rotation angle over the window
    net_turn_deg: float  # |psi(end) - psi(start)|
    reversals: int  # sign changes of the rotation rate


STEADY_DEG = 10.0  # below this attitude change (peak to peak) over the window: steady descent
TURN_DEG = 360.0  # at least this, one way, without reversals: tumbling


def classify(t: np.ndarray, psi: np.ndarray) -> Regime:
    """Regime of an attitude series psi(t) (rad) over its whole span (pass the window).

    steady: the attitude changes by less than ``STEADY_DEG`` peak to peak; tumbling: the
    rotation never reverses and makes at least ``TURN_DEG`` (two end-over-end flips of the
    symmetric plate); fluttering: the rate reverses at least twice and the attitude stays
    within half a turn (a bounded oscillation that never turns over); chaotic: both, the
    rate reverses and the plate turns over; anything else (a slow drift of the attitude,
    one way, under a full turn) is unsettled.
    """
    deg = np.degrees(psi)
    amp = float(deg.max() - deg.min())
    net = float(abs(deg[-1] - deg[0]))
    rate = np.gradient(deg, t)
    big = np.abs(rate) > 0.05 * max(float(np.max(np.abs(rate))), 1e-12)
    signs = np.sign(rate[big])
    rev = int(np.count_nonzero(signs[1:] != signs[:-1]))
    if amp < STEADY_DEG:
        name = "steady"
    elif rev == 0 and net >= TURN_DEG:
        name = "tumbling"
    elif rev >= 2 and amp < 180.0:
        name = "fluttering"
    elif rev >= 1 and amp >= 180.0:
        name = "chaotic"
    else:
        name = "unsettled"
    return Regime(name, amp, net, rev)


@dataclass
class FreeFallPoint:
    """One density of the sweep: every foil's regime, and medians over the foils of the
    means over the window (a foil that settles in another state than most is seen in
    the lists)."""

    model: str
    density_kg_m3: float
    i_star: float  # rho_s h / (rho_f l), l = the chord across the rotation axis
    terminal_m_s: float  # broadside terminal speed
    regime: str  # the regime of most foils
    regimes: list[str]
    amplitude_deg: float  # attitude change over the window, peak to peak
    alpha_deg: float  # angle of attack over the window (90: broadside to the path)
    descent_m_s: float  # descent speed over the window
    descent_each_m_s: list[float]
    alpha_each_deg: list[float]
    glide_deg: float  # angle of the mean path below the horizontal (90: straight down)
    froude: float  # descent_m_s / sqrt(g l)
    rate_star: float  # mean |d psi/dt| l / (2 U): the nondimensional rotation rate
    chord_m: float
    duration_s: float  # how long it was recorded

    @property
    def state(self) -> str:
        """The regime, a steady one named by its incidence."""
        if self.regime != "steady":
            return self.regime
        if self.alpha_deg > 80.0:
            return "steady, broadside"
        if self.alpha_deg < 10.0:
            return "steady, edge-on dive"
        return f"steady glide at alpha {self.alpha_deg:.0f} deg"


def free_fall_scenario(aero: dict, density: float, n: int, duration: float,
                       record_dt: float) -> Scenario:
    """Still air, at rest: no carrier speed, no launch speed, no wind, no ground."""
    return _base(aero, chaff={"count": n, "density_kg_m3": density},
                 extra={"carrier": {"mach": None, "speed_m_s": 0.0},
                        "launcher": {"speed_m_s": 0.0, "speed_dispersion_m_s": 0.0},
                        "atmosphere": {"wind_m_s": [0.0, 0.0, 0.0]},
                        "time": {"dt_s": record_dt, "duration_s": duration,
                                 "output_interval_s": duration}})


def _concat(tracks: list[Track]) -> Track:
    return Track(*(np.concatenate([getattr(t, f) for t in tracks])
                   for f in ("t", "pos", "vel", "quat")))


def _majority(names: list[str]) -> str:
    vals, counts = np.unique(names, return_counts=True)
    return str(vals[np.argmax(counts)])


def _window_regimes(tr: Track, t0: float, t1: float) -> list[Regime]:
    psi, _ = rotation_angle(tr)
    w = (tr.t >= t0 - 1e-12) & (tr.t <= t1 + 1e-12)
    return [classify(tr.t[w], psi[w, i]) for i in range(psi.shape[1])]


# Free-fall record: the regime is read over the last WINDOW_S seconds, once it is the same
# as over the WINDOW_S before (the transient from release over), between MIN_S and MAX_S.
WINDOW_S = 2.0
MIN_S = 4.0
MAX_S = 12.0
RECORD_DT = 4e-3  # sampling; a tumbling foil turns < 0.4 rad between samples (docs/plates.md)


def free_fall_track(aero: dict, density: float, pitch_deg=FREE_FALL_PITCH_DEG,
                    record_dt: float = RECORD_DT, window: float = WINDOW_S, min_s: float = MIN_S,
                    max_s: float = MAX_S, spin_star: float = 0.0, arch: str = "cpu",
                    threads: int | None = None) -> tuple[Scenario, Track]:
    """The foils' motion from release at rest, flat (nd up) but for ``pitch_deg``, turning
    about the span axis at ``spin_star`` = omega l / (2 U) (U the broadside terminal speed,
    l the chord a), until the majority regime of the last ``window`` matches the one before
    (or ``max_s``)."""
    sc = free_fall_scenario(aero, density, len(pitch_deg), max_s, record_dt)
    spin = 2.0 * spin_star * terminal_speed(sc) / sc.chaff.side_a_m
    per = int(round(window / record_dt))
    parts = []
    with Simulation(sc, arch=arch, threads=threads, state=_states(pitch_deg, spin=spin)) as sim:
        parts.append(record(sim, np.array([0.0])))
        while True:
            k0 = sim.steps + 1
            parts.append(record(sim, np.arange(k0, k0 + per) * record_dt))
            tr = _concat(parts)
            t = tr.t[-1]
            if t >= max_s - 1e-9:
                break
            if t >= min_s - 1e-9:
                now = _majority([r.regime for r in _window_regimes(tr, t - window, t)])
                before = _majority([r.regime for r in _window_regimes(tr, t - 2 * window,
                                                                     t - window)])
                if now == before and now != "unsettled":
                    break
    return sc, tr


def free_fall_point(model: str, aero: dict, density: float, pitch_deg=FREE_FALL_PITCH_DEG,
                    window: float = WINDOW_S, **kw) -> tuple[FreeFallPoint, Track]:
    """Regimes and means over the last ``window`` seconds of the record."""
    sc, tr = free_fall_track(aero, density, pitch_deg, window=window, **kw)
    psi, axis = rotation_angle(tr)
    w = tr.t >= tr.t[-1] - window - 1e-12
    tw = tr.t[w]
    span = tw[-1] - tw[0]
    regimes, amps, descent, glide, rates = [], [], [], [], []
    nd = tr.triads()[w][..., 1]
    vw = tr.vel[w]
    alpha = np.degrees(np.arcsin(np.minimum(1.0, np.abs(np.einsum("kni,kni->kn", nd, vw))
                                            / np.maximum(np.linalg.norm(vw, axis=2), 1e-12))))
    chords = np.where(axis == 2, sc.chaff.side_a_m, sc.chaff.side_b_m)
    for i in range(len(pitch_deg)):
        r = classify(tw, psi[w, i])
        regimes.append(r.regime)
        amps.append(r.amplitude_deg)
        d = tr.pos[w][-1, i] - tr.pos[w][0, i]
        descent.append(-d[1] / span)
        glide.append(math.degrees(math.atan2(-d[1], math.hypot(d[0], d[2]))))
        rates.append(abs(psi[w, i][-1] - psi[w, i][0]) / span)
    chord = float(np.median(chords))
    u = float(np.median(descent))
    alpha_each = np.mean(alpha, axis=0)
    point = FreeFallPoint(
        model=model, density_kg_m3=density, i_star=inertia_ratio(sc, chord),
        terminal_m_s=terminal_speed(sc), regime=_majority(regimes), regimes=regimes,
        amplitude_deg=float(np.median(amps)), alpha_deg=float(np.median(alpha_each)),
        descent_m_s=u, descent_each_m_s=[float(d) for d in descent],
        alpha_each_deg=[float(a) for a in alpha_each], glide_deg=float(np.median(glide)),
        froude=froude(u, chord),
        rate_star=float(np.median(rates)) * chord / (2.0 * u) if u > 0 else 0.0,
        chord_m=chord, duration_s=float(tr.t[-1]))
    return point, tr


# Densities of the sweep: I* = rho_s h / (rho_f l) from about 0.1 to 25 for the 0.1 mm
# foil and its 25 mm chord, across Belmonte's Fr_c; 7800 is the schema's foil, 2700 the
# shipped scenarios'.
SWEEP_DENSITIES = (10.0, 20.0, 30.0, 45.0, 60.0, 75.0, 100.0, 150.0, 250.0, 400.0, 700.0, 1200.0,
                   2700.0, 7800.0)
SHIPPED_DENSITY = 7800.0  # the schema's foil: 25 x 30 mm, 0.1 mm, steel-like
TUMBLING = "tumbling"


@dataclass
class Transition:
    """Where the majority regime of the sweep turns to tumbling (None: it never does, or
    it tumbles throughout)."""

    froude: float | None
    i_star: float | None
    below: str | None  # the regime just below
    note: str


def transition(points: list[FreeFallPoint]) -> Transition:
    """The first step of the sweep (in increasing I*) from a regime other than tumbling to
    tumbling, above which it tumbles throughout; Fr and I* there as geometric means of the
    two points."""
    pts = sorted(points, key=lambda p: p.i_star)
    tumbles = [p.regime == TUMBLING for p in pts]
    if not any(tumbles):
        return Transition(None, None, None, "no tumbling in the sweep")
    if all(tumbles):
        return Transition(None, None, None, "tumbling throughout the sweep")
    k = len(pts)
    while k > 0 and tumbles[k - 1]:
        k -= 1
    if k == len(pts):
        return Transition(None, None, None, "the heaviest plates of the sweep do not tumble")
    lo, hi = pts[k - 1], pts[k]
    fr = math.sqrt(lo.froude * hi.froude) if lo.froude > 0 and hi.froude > 0 else None
    return Transition(fr, math.sqrt(lo.i_star * hi.i_star), lo.regime,
                      f"{lo.regime} at I* = {lo.i_star:.2f} (Fr {lo.froude:.2f}), tumbling from "
                      f"I* = {hi.i_star:.2f} (Fr {hi.froude:.2f})")


def free_fall_sweep(model: str, aero: dict, densities=SWEEP_DENSITIES, display=None, **kw
                    ) -> tuple[list[FreeFallPoint], dict[float, Track]]:
    points, tracks = [], {}
    for rho_s in densities:
        if display:
            display.status(f"free fall, {model}: {rho_s:g} kg/m^3")
        p, tr = free_fall_point(model, aero, rho_s, **kw)
        points.append(p)
        tracks[rho_s] = tr
        if display:
            display.advance()
    return points, tracks


# --- Comparison 2: autorotation ----------------------------------------------------------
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
    sc = _base(aero, chaff={"count": 1})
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


# --- Comparison 3: release at Mach 0.7 ---------------------------------------------------
RELEASE_PITCH_DEG = tuple(float(p) for p in range(-20, 95, 5))


@dataclass
class Release:
    model: str
    pitch_deg: list[float]
    alpha0_deg: list[float]
    distance_m: list[float]  # path length relative to the air until 10 % of the airspeed
    time_s: list[float]  # time until 10 % (nan: not within the run; distance then to its end)
    edge_on_s: list[float]  # total time with alpha < 10 deg before that
    edge_on_spell_s: list[float]  # the longest uninterrupted spell of it
    speed0_m_s: float
    bound_broadside_m: float  # L ln 10, L = 2 m / (rho S C_N): the shortest flight
    bound_edge_on_m: float  # L ln 10 with cx0: the longest without gravity
    duration_s: float  # how long it was run (until every foil was below 10 %, or the limit)


RELEASE_DT = 5e-4  # dt_s of the release runs: the sampling up to 0.1 s


def release_times(duration: float) -> np.ndarray:
    """Sampling of the release: 0.5 ms to 0.1 s, 2 ms to 1 s, 10 ms after."""
    t = np.concatenate([np.arange(0, 200) * RELEASE_DT, 0.1 + np.arange(0, 450) * 2e-3,
                        np.arange(1.0, duration + 1e-9, 1e-2)])
    return np.round(t / RELEASE_DT) * RELEASE_DT


def _spells(on: np.ndarray, dt: np.ndarray) -> tuple[float, float]:
    """Total and longest uninterrupted time of the samples ``on`` (each lasting dt)."""
    total = best = run = 0.0
    for flag, d in zip(on, dt):
        run = run + d if flag else 0.0
        total += d if flag else 0.0
        best = max(best, run)
    return total, best


def release(model: str, aero: dict, pitch_deg=RELEASE_PITCH_DEG, duration: float = 5.0,
            arch: str = "cpu", threads: int | None = None) -> tuple[Release, Track]:
    """One foil per initial pitch, launched as in the shipped sled scenario (its foil, the
    carrier at Ma 0.7 and 25 m/s up the tube), isolated, without the ground; run until
    every foil's airspeed is below 10 % of the start, or ``duration``."""
    from taichi_chaff.physics.launcher import carrier_speed

    sled = load_scenario(default_scenario_path())
    sc = _base(aero, chaff={"count": len(pitch_deg)},
               extra={"time": {"dt_s": RELEASE_DT, "duration_s": duration,
                               "output_interval_s": duration},
                      "launcher": {"speed_dispersion_m_s": 0.0}})
    v0 = (carrier_speed(sc) * np.asarray(sc.carrier.direction)
          + sled.launcher.speed_m_s * np.asarray(sc.launcher.direction))
    s0 = float(np.linalg.norm(v0))
    times = release_times(duration)
    parts = []
    with Simulation(sc, arch=arch, threads=threads, state=_states(pitch_deg, vel=v0)) as sim:
        for chunk in np.array_split(times, max(1, int(np.ceil(duration / 0.1)))):
            if len(chunk):
                parts.append(record(sim, chunk))
                if np.all(np.linalg.norm(parts[-1].vel[-1], axis=1) <= SPEED_FRACTION * s0):
                    break
    tr = _concat(parts)
    speed = np.linalg.norm(tr.vel, axis=2)  # still air
    nd = tr.triads()[..., 1]
    alpha = np.degrees(np.arcsin(np.minimum(1.0, np.abs(np.einsum("kni,kni->kn", nd, tr.vel))
                                            / np.maximum(speed, 1e-12))))
    dt = np.diff(tr.t)
    step_len = 0.5 * (speed[1:] + speed[:-1]) * dt[:, None]
    dist, tend, edge, spell = [], [], [], []
    for i in range(len(pitch_deg)):
        below = np.nonzero(speed[:, i] <= SPEED_FRACTION * s0)[0]
        k = int(below[0]) if len(below) else len(tr.t) - 1
        dist.append(float(step_len[:k, i].sum()))
        tend.append(float(tr.t[k]) if len(below) else float("nan"))
        total, best = _spells(alpha[:k, i] < EDGE_ON_DEG, dt[:k])
        edge.append(total)
        spell.append(best)
    rho = isa(sc.atmosphere.altitude_m, sc.atmosphere.temperature_offset_k).density_kg_m3
    mach0 = s0 / isa(sc.atmosphere.altitude_m, sc.atmosphere.temperature_offset_k).sound_speed_m_s
    length = 2.0 * sc.chaff.mass_kg / (rho * sc.chaff.side_a_m * sc.chaff.side_b_m)
    cn = broadside_cn(sc, mach0)
    cx0 = float(scenario_table(sc.aero).lookup(mach0, 0.0, 0.0)[0])
    out = Release(model=model, pitch_deg=list(map(float, pitch_deg)),
                  alpha0_deg=[float(a) for a in alpha[0]], distance_m=dist, time_s=tend,
                  edge_on_s=edge, edge_on_spell_s=spell, speed0_m_s=s0,
                  bound_broadside_m=length / cn * math.log(1 / SPEED_FRACTION),
                  bound_edge_on_m=length / cx0 * math.log(1 / SPEED_FRACTION),
                  duration_s=float(tr.t[-1]))
    return out, tr


# --- Plots -------------------------------------------------------------------------------
_MARKS = {"steady": "o", "fluttering": "s", "tumbling": "^", "chaotic": "*", "unsettled": "x"}


def plot_free_fall(points: dict[str, list[FreeFallPoint]], tracks: dict[str, dict], path: Path):
    """Regimes against Fr, with Belmonte's transition; descent speed over the broadside
    terminal speed against I*; the rotation rate of the schema's foil after release."""
    fig, axes = plt.subplots(1, 3, figsize=(16, 5))
    names = list(points)
    ax = axes[0]
    ax.axvspan(BELMONTE_FR_C - BELMONTE_FR_C_ERR, BELMONTE_FR_C + BELMONTE_FR_C_ERR, color="0.85")
    ax.axvline(BELMONTE_FR_C, color="k", lw=1, label="Belmonte et al. 1998: Fr_c = 0.67 ± 0.05")
    for j, name in enumerate(names):
        for p in points[name]:
            ax.scatter(p.froude, j, marker=_MARKS[p.regime], s=70, color=f"C{j}")
    for reg, m in _MARKS.items():
        ax.scatter([], [], marker=m, color="0.3", label=reg)
    ax.set_xscale("log")
    ax.set_yticks(range(len(names)), names)
    ax.set_ylim(-0.6, len(names) - 0.4)
    ax.set_xlabel("Fr = U / sqrt(g l), U the mean descent speed")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3)
    ax.set_title("regime of the free fall (I* swept)")
    ax = axes[1]
    for j, name in enumerate(names):
        ps = sorted(points[name], key=lambda p: p.i_star)
        ax.plot([p.i_star for p in ps], [p.descent_m_s / p.terminal_m_s for p in ps], label=name,
                **_style(j))
    ax.axhline(1.0, color="k", lw=1, ls="--", label="broadside terminal speed")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("I* = rho_s h / (rho_f l)")
    ax.set_ylabel("descent speed / sqrt(2 m g / (rho S C_N))")
    ax.legend(fontsize=7)
    ax.set_title("descent speed (median of the foils)")
    ax = axes[2]
    for j, name in enumerate(names):
        tr = tracks[name].get(SHIPPED_DENSITY)
        if tr is None:
            continue
        psi, _ = rotation_angle(tr)
        p = next(q for q in points[name] if q.density_kg_m3 == SHIPPED_DENSITY)
        rate = np.gradient(psi[:, 0], tr.t) * p.chord_m / (2.0 * p.terminal_m_s)
        st = _style(j)
        ax.plot(tr.t, rate, color=st["color"], ls=st["ls"], lw=1, label=f"{name}: {p.state}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("omega l / (2 U_broadside)")
    ax.set_title(f"schema's foil, {SHIPPED_DENSITY:g} kg/m^3, released at 2 deg")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _style(j: int) -> dict:
    """Line style of the j-th model: colour, marker and size, so that curves that coincide
    stay visible (the larger markers under the smaller)."""
    return dict(color=f"C{j}", marker="os^D"[j % 4], markersize=10 - 2 * (j % 4),
                ls=("-", "--", "-.", ":")[j % 4])


def plot_autorotation(results: dict[str, Autorotation], path: Path):
    """The plate turned at constant rates: mean torque, lift and drag; the free plate's
    rate after its release at Smith's."""
    fig, axes = plt.subplots(1, 4, figsize=(19, 4.8))
    for j, (name, a) in enumerate(results.items()):
        st = _style(j)
        axes[0].plot(a.driven_rates, a.driven_cm, label=name, **st)
        axes[1].plot(a.driven_rates, a.driven_cl, label=name, **st)
        axes[2].plot(a.driven_rates, a.driven_cd, label=name, **st)
        axes[3].plot(a.series_flow_times, a.series_rate, color=st["color"], ls=st["ls"], label=name)
    axes[0].axhline(0.0, color="k", lw=1)
    axes[0].axvline(SMITH_RATE, color="k", ls="--", lw=1, label="Smith 1970: free at 0.35")
    axes[0].set_yscale("symlog", linthresh=1e-3)
    axes[0].set_ylabel("mean torque / (q S c)   (> 0: the flow drives)")
    axes[1].plot([SMITH_RATE], [SMITH_CL_MEAN], "ks", label="Smith 1970: mean 2.20")
    axes[1].set_ylabel("mean lift coefficient (Magnus sense)")
    axes[2].plot([SMITH_RATE], [SMITH_CD_MEAN], "ks", label="Smith 1970: mean 1.60")
    axes[2].set_ylabel("mean drag coefficient")
    for ax in axes[:3]:
        ax.set_xlabel("imposed rate omega c / (2 V)")
        ax.legend(fontsize=7)
    axes[0].set_title("plate turned at a constant rate")
    axes[3].axhline(SMITH_RATE, color="k", ls="--", lw=1, label="Smith 1970: 0.35")
    axes[3].set_xlabel("flow times t V / c")
    axes[3].set_ylabel("omega c / (2 V)")
    axes[3].set_title("free on its pin, released at 0.35")
    axes[3].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_release(results: dict[str, Release], path: Path):
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8))
    for j, (name, r) in enumerate(results.items()):
        axes[0].plot(r.pitch_deg, r.distance_m, label=name, **_style(j))
        axes[1].plot(r.pitch_deg, np.maximum(r.edge_on_s, 1e-4), label=name, **_style(j))
    r = next(iter(results.values()))
    axes[0].axhline(r.bound_broadside_m, color="k", ls="--", lw=1, label="broadside: L ln 10")
    axes[0].axhline(r.bound_edge_on_m, color="k", ls=":", lw=1, label="edge-on (cx0): L ln 10")
    axes[0].set_yscale("log")
    axes[0].set_ylabel("path through the air until 10 % of the airspeed (m)")
    axes[1].set_yscale("log")
    axes[1].set_ylabel(f"time with alpha < {EDGE_ON_DEG:g} deg (s; 1e-4: none)")
    for ax in axes:
        ax.set_xlabel("initial pitch (deg; alpha at release = |pitch - 6 deg|)")
        ax.legend(fontsize=7)
    axes[0].set_title("release at Ma 0.7 (sled), one foil per pitch")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --- The suite ---------------------------------------------------------------------------
def _fmt(x, spec=".2f") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def summary_rows(ff: dict, spun: dict, trans: dict, auto: dict, rel: dict) -> list[dict]:
    """One row per comparison and model: ours, the published value, a note."""
    rows = []
    for name in ff:
        shipped = next(p for p in ff[name] if p.density_kg_m3 == SHIPPED_DENSITY)
        s = spun[name]
        t = trans[name]
        fr_t = froude(shipped.terminal_m_s, shipped.chord_m)
        rows.append({"comparison": "free fall: flutter-to-tumble Fr_c", "model": name,
                     "ours": _fmt(t.froude), "published": "0.67 ± 0.05 (Belmonte et al. 1998)",
                     "note": t.note})
        rows.append({"comparison": f"free fall: the schema's foil ({SHIPPED_DENSITY:g} kg/m^3, "
                                   f"I* {shipped.i_star:.1f})", "model": name,
                     "ours": f"{shipped.state}, {shipped.descent_m_s:.2f} m/s, path "
                             f"{shipped.glide_deg:.0f} deg",
                     "published": f"tumbling: Fr {fr_t:.1f} on the broadside terminal speed "
                                  f"{shipped.terminal_m_s:.2f} m/s, above Fr_c",
                     "note": f"U / U_broadside {shipped.descent_m_s / shipped.terminal_m_s:.2f}; "
                             f"released spinning at omega l / (2 U) = {SMITH_RATE}: {s.state}, "
                             f"{s.descent_m_s:.2f} m/s"})
    for name, a in auto.items():
        k = int(np.argmin(np.abs(np.asarray(a.driven_rates) - SMITH_RATE)))
        rows.append({"comparison": "pinned plate in a wind: omega c / (2 V)", "model": name,
                     "ours": f"{a.rate_end:.3f} (released at {a.rate0:.2f})",
                     "published": "0.35 (Smith 1970, Re 240 000)",
                     "note": f"{a.turns:.1f} turns, then held at alpha {a.alpha_end_deg:.0f} deg; "
                             f"mean torque turned at 0.35: {a.driven_cm[k]:+.3f} q S c"})
        rows.append({"comparison": "pinned plate in a wind: mean CL / CD", "model": name,
                     "ours": f"{a.cl_mean:.2f} / {a.cd_mean:.2f} free; {a.driven_cl[k]:.2f} / "
                             f"{a.driven_cd[k]:.2f} turned at 0.35",
                     "published": "2.20 / 1.60 (Smith 1970)",
                     "note": "free: last tenth of the run; turned: mean over a revolution"})
    for name, r in rel.items():
        k0 = r.pitch_deg.index(0.0) if 0.0 in r.pitch_deg else 0
        d = np.asarray(r.distance_m)
        e = np.asarray(r.edge_on_s)
        rows.append({"comparison": "release at Ma 0.7: path to 10 % of the airspeed (m)",
                     "model": name, "ours": f"{d[k0]:.1f} at pitch 0; {d.min():.1f}-{d.max():.1f}",
                     "published": f"bounds: broadside {r.bound_broadside_m:.2f}, edge-on "
                                  f"{r.bound_edge_on_m:.0f} (without gravity)",
                     "note": "no published single-foil data at Ma 0.7"})
        rows.append({"comparison": f"release at Ma 0.7: time edge-on, alpha < {EDGE_ON_DEG:g} deg "
                                   "(s)", "model": name,
                     "ours": f"{e[k0]:.3f} at pitch 0; {e.min():.3f}-{e.max():.3f}",
                     "published": "-", "note": "before the airspeed falls to 10 %"})
    return rows


def _plain(x):
    """``x`` for strict JSON: NaN (a flight not ended within its run) as null, NumPy
    scalars as Python numbers."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return None if math.isnan(x) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    return x


def markdown_table(rows: list[dict]) -> str:
    keys = ("comparison", "model", "ours", "published", "note")
    out = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    out += ["| " + " | ".join(str(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(out)


def run_plates(out: Path, names: list[str] | None = None, densities=SWEEP_DENSITIES,
               arch: str = "cpu", threads: int | None = None, quiet: bool = False) -> list[dict]:
    """All three comparisons for every model of ``models()`` (or ``names``): prints the
    summary table, writes ``plates.json``, ``summary.csv``, ``summary.md`` and the plots
    ``free_fall.png``, ``autorotation.png``, ``release.png`` into ``out``."""
    out = check_output_dir(out)
    settings = models()
    names = names or list(settings)
    densities = tuple(sorted(set(densities) | {SHIPPED_DENSITY}))
    ff, spun, tracks, trans, auto, rel = {}, {}, {}, {}, {}, {}
    with Display("plates", len(names) * (len(densities) + 3), quiet) as display:
        for name in names:
            aero = settings[name]
            ff[name], tracks[name] = free_fall_sweep(name, aero, densities, display, arch=arch,
                                                     threads=threads)
            trans[name] = transition(ff[name])
            display.status(f"free fall, {name}: spinning at release")
            spun[name], _ = free_fall_point(name, aero, SHIPPED_DENSITY, spin_star=SMITH_RATE,
                                            arch=arch, threads=threads)
            display.advance()
            display.status(f"pinned plate, {name}")
            auto[name] = autorotation(name, aero)
            display.advance()
            display.status(f"release at Ma 0.7, {name}")
            rel[name], _ = release(name, aero, arch=arch, threads=threads)
            display.advance()
    rows = summary_rows(ff, spun, trans, auto, rel)
    out.mkdir(parents=True, exist_ok=True)
    plot_free_fall(ff, tracks, out / "free_fall.png")
    plot_autorotation(auto, out / "autorotation.png")
    plot_release(rel, out / "release.png")
    data = {"models": {n: {"aero": settings[n], "label": label(n)} for n in names},
            "free_fall": {n: [{**asdict(p), "state": p.state} for p in ff[n]] for n in names},
            "free_fall_spinning": {n: {**asdict(spun[n]), "state": spun[n].state} for n in names},
            "transition": {n: asdict(trans[n]) for n in names},
            "autorotation": {n: asdict(auto[n]) for n in names},
            "release": {n: asdict(rel[n]) for n in names},
            "summary": rows}
    (out / "plates.json").write_text(json.dumps(_plain(data), indent=1) + "\n", encoding="utf-8")
    with open(out / "summary.csv", "w", newline="", encoding="utf-8") as f:
        wr = csv.DictWriter(f, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    text = markdown_table(rows)
    (out / "summary.md").write_text(text + "\n", encoding="utf-8")
    if not quiet:
        print(text)
    return rows
