"""The carrier's body and exhaust plume as quads for the rasteriser (docs/rendering.md,
"The carrier").

The carrier's centre moves from the launcher's position at launch along
``carrier.direction`` at the carrier's speed (before launch it approaches it). Each
camera sees the body as one quad, the carrier's length by its diameter, in the plane
through the carrier's axis that faces the camera (a side-on cylinder's silhouette), and
the plume as ``plume_segments`` such quads behind it, widening linearly from the nozzle
by ``plume_spread`` while the gas's excess temperature over the air decays exponentially
with the distance from the nozzle. The quads go through the chaffs' chain: grey-body
emission, atmosphere, background, rasterisation, PSF, detector.
"""

from __future__ import annotations

import numpy as np

from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.scenario.schema import Scenario

GAMMA_AIR = 1.4
# Turbulent boundary layer: r = Pr^(1/3) with Pr = 0.71 for air (White, Viscous Fluid Flow).
RECOVERY_FACTOR = 0.71 ** (1.0 / 3.0)


def carrier_motion(sc: Scenario) -> tuple[float, float]:
    """The carrier's speed (m/s) and Mach number in the scenario's atmosphere."""
    atm = isa(sc.atmosphere.altitude_m, sc.atmosphere.temperature_offset_k)
    c = sc.carrier
    speed = c.speed_m_s if c.speed_m_s is not None else c.mach * atm.sound_speed_m_s
    return speed, speed / atm.sound_speed_m_s


def recovery_temperature(air_k: float, mach: float) -> float:
    """Adiabatic-wall temperature T (1 + r (gamma - 1)/2 M^2) of a surface in flight."""
    return air_k * (1.0 + RECOVERY_FACTOR * 0.5 * (GAMMA_AIR - 1.0) * mach**2)


class CarrierQuads:
    """Quads (centres, axes, temperatures, emissivities) of the carrier as one camera sees it."""

    def __init__(self, sc: Scenario, air_k: float):
        sig, self.air_k = sc.carrier.signature, air_k
        self.sig = sig
        speed, mach = carrier_motion(sc)
        self.velocity = speed * np.asarray(sc.carrier.direction, float)
        self.direction = np.asarray(sc.carrier.direction, float)
        self.start = np.asarray(sc.launcher.position_m, float)
        body_k = (recovery_temperature(air_k, mach) if sig.body_temperature_k == "recovery"
                  else sig.body_temperature_k)
        n = sig.plume_segments if sig.plume_length_m > 0 else 0
        s = (np.arange(n) + 0.5) / max(n, 1) * sig.plume_length_m  # from the nozzle
        self.offset = np.concatenate([[0.0], -(0.5 * sig.body_length_m + s)])  # along the axis
        self.length = np.concatenate([[sig.body_length_m], np.full(n, sig.plume_length_m / max(n, 1))])
        self.width = np.concatenate([[sig.body_diameter_m], sig.plume_diameter_m
                                     * (1.0 + (sig.plume_spread - 1.0) * s / max(sig.plume_length_m, 1e-9))])
        self.temperature = np.concatenate([[body_k], air_k + (sig.plume_temperature_k - air_k)
                                           * np.exp(-s / sig.plume_decay_m)])
        self.emissivity = np.concatenate([[sig.body_emissivity], np.full(n, sig.plume_emissivity)])

    def centre(self, t: float) -> np.ndarray:
        return self.start + self.velocity * t

    def quads(self, eye: np.ndarray, t: float, side_a: float, side_b: float):
        """Centres (M, 3) and axes (M, 3, 3) at time t for a camera at ``eye``: column 0 along
        the carrier (scaled so that the rasteriser's chaff side ``side_a`` spans the quad's
        length), column 2 across it, facing the camera (scaled likewise by ``side_b``)."""
        d = self.direction
        pos = self.centre(t) + self.offset[:, None] * d
        across = np.cross(d, pos - eye)
        norm = np.linalg.norm(across, axis=1, keepdims=True)
        across = np.where(norm > 0, across / np.maximum(norm, 1e-300), 0.0)  # end-on: not drawn
        axes = np.zeros((len(pos), 3, 3))
        axes[:, :, 0] = d * (self.length / side_a)[:, None]
        axes[:, :, 1] = np.cross(d, across)
        axes[:, :, 2] = across * (self.width / side_b)[:, None]
        return pos, axes
