"""Comparison 3 of the plates (docs/plates.md): the release at Mach 0.7.

One foil per initial pitch released at the sled's conditions: the path length relative to
the air until its airspeed falls to 10 %, and how long its edge-on flight
(``alpha < 10 deg``) lasts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from taichi_chaff.physics.aero import scenario_table
from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.physics.launcher import carrier_speed
from taichi_chaff.physics.solver import Simulation
from taichi_chaff.scenario.load import default_scenario_path, load_scenario
from taichi_chaff.validation.plates import rig

EDGE_ON_DEG = 10.0  # edge-on flight is alpha below this
SPEED_FRACTION = 0.10  # the flight ends when the airspeed falls to this share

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
            arch: str = "cpu", threads: int | None = None) -> tuple[Release, rig.Track]:
    """One foil per initial pitch, launched as in the shipped sled scenario (its foil, the
    carrier at Ma 0.7 and 25 m/s up the tube), isolated, without the ground; run until
    every foil's airspeed is below 10 % of the start, or ``duration``."""
    sled = load_scenario(default_scenario_path())
    sc = rig.base_scenario(aero, chaff={"count": len(pitch_deg)},
               extra={"time": {"dt_s": RELEASE_DT, "duration_s": duration,
                               "output_interval_s": duration},
                      "launcher": {"speed_dispersion_m_s": 0.0}})
    v0 = (carrier_speed(sc) * np.asarray(sc.carrier.direction)
          + sled.launcher.speed_m_s * np.asarray(sc.launcher.direction))
    s0 = float(np.linalg.norm(v0))
    times = release_times(duration)
    parts = []
    with Simulation(sc, arch=arch, threads=threads, state=rig.plate_states(pitch_deg, vel=v0)) as sim:
        for chunk in np.array_split(times, max(1, int(np.ceil(duration / 0.1)))):
            if len(chunk):
                parts.append(rig.record(sim, chunk))
                if np.all(np.linalg.norm(parts[-1].vel[-1], axis=1) <= SPEED_FRACTION * s0):
                    break
    tr = rig.concat_tracks(parts)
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
    cn = rig.broadside_cn(sc, mach0)
    cx0 = float(scenario_table(sc.aero).lookup(mach0, 0.0, 0.0)[0])
    out = Release(model=model, pitch_deg=list(map(float, pitch_deg)),
                  alpha0_deg=[float(a) for a in alpha[0]], distance_m=dist, time_s=tend,
                  edge_on_s=edge, edge_on_spell_s=spell, speed0_m_s=s0,
                  bound_broadside_m=length / cn * math.log(1 / SPEED_FRACTION),
                  bound_edge_on_m=length / cx0 * math.log(1 / SPEED_FRACTION),
                  duration_s=float(tr.t[-1]))
    return out, tr

