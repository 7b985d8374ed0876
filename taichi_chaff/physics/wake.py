"""The carrier's far wake: the air the carrier drags along behind it, in the ground frame.

The self-similar axisymmetric far wake (Tennekes & Lumley, A First Course in Turbulence,
1972, sec. 4.2; Pope, Turbulent Flows, 2000, sec. 5.4.4): at a distance s behind the
carrier and r from its axis the air moves along the carrier's path at

    u_d = u_s(s) exp(-ln 2 r^2 / r_h(s)^2),

with the momentum deficit set by the drag D = rho U int u_d dA, so that
u_s r_h^2 = ln 2 C_D A U / (2 pi), and the spreading rate S = (U / u_s) dr_h/ds (0.51,
Pope's Table 5.3, from Uberoi & Freymuth 1970), so that r_h^3 = 3 S ln 2 C_D A (s + s0)
/ (2 pi): u_s ~ s^(-2/3), r_h ~ s^(1/3). The virtual origin s0 makes u_s = U at the
carrier's base. With the ground plane on, an image wake below the ground keeps the
air's motion parallel to it (docs/model.md, "The carrier's wake").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.scenario.schema import Scenario

LN2 = math.log(2.0)


@dataclass(frozen=True)
class WakeModel:
    origin: np.ndarray  # the wake axis's point at t = 0 (the carrier's base), m
    direction: np.ndarray  # unit, the carrier's motion
    speed: float  # U, m/s
    k: float  # r_h^3 = k (s + s0), m^2
    r0sq: float  # r_h^2 at the base: ln 2 C_D A / (2 pi), m^2
    s0: float  # the virtual origin, m
    ground_h: float | None  # the ground plane's height, or None: no image

    @classmethod
    def of(cls, sc: Scenario, speed: float) -> WakeModel:
        w = sc.carrier.wake
        drag_area = w.drag_area_m2
        if drag_area is None:
            rho = isa(sc.atmosphere.altitude_m, sc.atmosphere.temperature_offset_k).density_kg_m3
            drag_area = w.drag_n / (0.5 * rho * speed * speed)
        origin = np.array(sc.launcher.position_m, dtype=np.float64)
        if w.axis_height_m is not None:
            origin[1] = w.axis_height_m
        k = 3.0 * w.spreading_rate * LN2 * drag_area / (2.0 * math.pi)
        r0sq = LN2 * drag_area / (2.0 * math.pi)
        return cls(origin=origin, direction=np.asarray(sc.carrier.direction, dtype=np.float64),
                   speed=speed, k=k, r0sq=r0sq, s0=r0sq**1.5 / k,
                   ground_h=sc.ground.height_m if sc.ground.enabled else None)

    def deficit(self, s, r2):
        """u_d (m/s) at distance s behind the base and squared radius r2 from the axis;
        zero ahead of the base."""
        s = np.asarray(s, dtype=np.float64)
        rh2 = np.cbrt(self.k * (np.maximum(s, 0.0) + self.s0)) ** 2
        return np.where(s > 0.0, self.speed * self.r0sq / rh2 * np.exp(-LN2 * r2 / rh2), 0.0)

    def velocity(self, x, t: float) -> np.ndarray:
        """(N, 3) air velocity of the wake (and of its ground image) at points x, time t."""
        x = np.atleast_2d(x)
        base = self.origin + self.speed * t * self.direction
        out = np.zeros_like(x, dtype=np.float64)
        axes = [(base, self.direction)]
        if self.ground_h is not None:  # the image: mirrored in the ground plane
            mirror = np.array([1.0, -1.0, 1.0])
            axes.append((base * mirror + [0.0, 2.0 * self.ground_h, 0.0], self.direction * mirror))
        for c, e in axes:
            d = c - x
            s = d @ e
            r2 = np.einsum("ij,ij->i", d, d) - s * s
            out += self.deficit(s, r2)[:, None] * e
        return out


def air_velocity(wind, wake: WakeModel | None, x, t: float) -> np.ndarray:
    """(N, 3) air velocity at points x, time t: the wind, plus the carrier's wake if any."""
    air = np.broadcast_to(np.asarray(wind, dtype=np.float64), np.shape(x)).copy()
    if wake is not None:
        air += wake.velocity(x, t)
    return air
