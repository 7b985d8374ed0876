"""The plates' common rig (docs/plates.md): the aerodynamic models compared, the scenario
of isolated foils they run in, the foils' starting states, the recorded motion.

Every comparison takes the aerodynamic settings as a dict of ``aero`` options, so each
model or preset of the schema plugs in as one entry of ``models()``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from taichi_chaff.physics.aero import scenario_table
from taichi_chaff.physics.launcher import CloudState, triad_from_angles
from taichi_chaff.physics.solver import Simulation
from taichi_chaff.scenario.load import default_scenario_path, load_scenario
from taichi_chaff.scenario.schema import Aero, Scenario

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


def base_scenario(aero: dict, chaff: dict | None = None, extra: dict | None = None) -> Scenario:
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


def plate_states(pitch_deg, pos=None, vel=None, spin: float = 0.0) -> CloudState:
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



def concat_tracks(tracks: list[Track]) -> Track:
    """The tracks one after the other."""
    return Track(*(np.concatenate([getattr(t, f) for t in tracks])
                   for f in ("t", "pos", "vel", "quat")))
