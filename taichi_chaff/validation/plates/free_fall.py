"""Comparison 1 of the plates (docs/plates.md): free fall in still air.

A few foils released at rest with small pitch perturbations; the regime (steady descent,
fluttering, tumbling, chaotic) is read from the attitude time series, with the mean
descent speed and the glide angle, over a sweep of the dimensionless moment of inertia
``I* = rho_s h / (rho_f l)`` (Andersen, Pesavento & Wang, J. Fluid Mech. 541, 2005). The
flutter-to-tumble transition is compared with Belmonte, Eisenberg & Moses, Phys. Rev.
Lett. 81, 345 (1998): ``Fr_c = 0.67 +- 0.05``; the schema's foil's descent speed with its
broadside terminal speed ``sqrt(2 m g / (rho S C_N))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.physics.solver import G0, Simulation
from taichi_chaff.scenario.schema import Scenario
from taichi_chaff.validation.plates.rig import (
    Track,
    base_scenario,
    broadside_cn,
    concat_tracks,
    plate_states,
    record,
)

# Belmonte, Eisenberg & Moses, PRL 81, 345 (1998), abstract: "The transition from flutter
# to tumble occurs at Fr_c = 0.67 +- 0.05", Fr "being the ratio of characteristic times
# for downward motion and pendular oscillations".
BELMONTE_FR_C = 0.67
BELMONTE_FR_C_ERR = 0.05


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


FREE_FALL_PITCH_DEG = (2.0, 4.0, 6.0, 8.0, 10.0)  # small perturbations of the flat plate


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
    return base_scenario(aero, chaff={"count": n, "density_kg_m3": density},
                 extra={"carrier": {"mach": None, "speed_m_s": 0.0},
                        "launcher": {"speed_m_s": 0.0, "speed_dispersion_m_s": 0.0},
                        "atmosphere": {"wind_m_s": [0.0, 0.0, 0.0]},
                        "time": {"dt_s": record_dt, "duration_s": duration,
                                 "output_interval_s": duration}})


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
    with Simulation(sc, arch=arch, threads=threads, state=plate_states(pitch_deg, spin=spin)) as sim:
        parts.append(record(sim, np.array([0.0])))
        while True:
            k0 = sim.steps + 1
            parts.append(record(sim, np.arange(k0, k0 + per) * record_dt))
            tr = concat_tracks(parts)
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


def rate_series(track: Track, point: FreeFallPoint) -> tuple[np.ndarray, np.ndarray]:
    """(t, omega l / (2 U)) of the first foil of ``track``, U the broadside terminal speed
    and l the chord of ``point``, the track's analysis."""
    psi, _ = rotation_angle(track)
    return track.t, np.gradient(psi[:, 0], track.t) * point.chord_m / (2.0 * point.terminal_m_s)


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

