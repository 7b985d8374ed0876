"""When a run stops to look at the cloud: output times and camera frame times, in steps.

Every time is a whole number of steps of ``time.dt_s``; the step loop visits the union
of the steps its observers are due at (docs/architecture.md, "Observers").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from taichi_chaff.errors import ConfigError
from taichi_chaff.scenario.schema import Scenario


def _whole_steps(value: float, dt: float, key: str) -> int:
    n = int(round(value / dt))
    if abs(n * dt - value) > 1e-9 * max(value, dt):
        raise ConfigError(f"{key}: frame times must be whole multiples of time.dt_s ({dt:g} s)")
    return n


@dataclass(frozen=True)
class Schedule:
    """``per``: steps between outputs; ``n_out``: outputs after t = 0; ``frames``: step ->
    indices of the cameras that take a frame there (up to the last output; the frames before
    launch are not steps: ``Renderer.pre_launch``)."""

    per: int
    n_out: int
    frames: dict[int, list[int]]

    @property
    def last(self) -> int:
        return self.per * self.n_out

    @property
    def outputs(self) -> frozenset[int]:
        return frozenset(range(0, self.last + 1, self.per))

    def is_output(self, step: int) -> bool:
        return step % self.per == 0


def schedule(sc: Scenario) -> Schedule:
    per = int(round(sc.time.output_interval_s / sc.time.dt_s))
    if abs(per * sc.time.dt_s - sc.time.output_interval_s) > 1e-9 * sc.time.output_interval_s:
        raise ConfigError("time.output_interval_s: must be a whole multiple of time.dt_s")
    n_out = int(np.floor(sc.time.duration_s / sc.time.output_interval_s + 1e-9))
    frames: dict[int, list[int]] = {}
    for i, cam in enumerate(sc.cameras):
        every = _whole_steps(1.0 / cam.frame_rate_hz, sc.time.dt_s, f"cameras.{i}.frame_rate_hz")
        if every < 1:
            raise ConfigError(f"cameras.{i}.frame_rate_hz: the frame interval is shorter than time.dt_s")
        first = _whole_steps(cam.start_s, sc.time.dt_s, f"cameras.{i}.start_s") - cam.lead_in_frames * every
        for step in range(first, per * n_out + 1, every):  # from launch; earlier: Renderer.pre_launch
            if step >= 0:
                frames.setdefault(step, []).append(i)
    return Schedule(per, n_out, frames)
