"""The physics terms of a step, as one set of switches derived from the scenario.

The Taichi step (``kernels/dynamics.py``, ``kernels/interference.py``) reads the
switches at run time, from its parameters (``Terms.switches``), so that every set of
terms runs the same compiled kernels; the NumPy oracle (``physics/reference.py``) reads
the same object. A new term is one field here, one schema section, one kernel function
and one oracle function (docs/architecture.md, "Where new work goes").
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from taichi_chaff.scenario.schema import Scenario

# Not read at run time: the driver launches the interference stage or not, packets change
# the field set (kernels.dynamics.ChaffFields, its ``packets``), and ``adaptive`` is the
# step kernels' compile-time argument (its loop over the steps is the kernel's bulk)
NOT_SWITCHES = ("interference", "packets", "adaptive")


@dataclass(frozen=True)
class Terms:
    """Which terms the step evaluates."""

    aero: bool  # aerodynamic force and lift moment (sec. 2)
    damping: bool  # the strip damping moment (eq. 19)
    euler: bool  # Euler's equations; else the scalar J of eqs. (16)-(18)
    ground: bool  # the ground plane
    adaptive: bool  # per-chaff adaptive steps (time.rtol)
    plate: bool  # the quasi-steady plate model's terms
    interference: bool  # the wake factors of sec. 3.2
    wake: bool  # the carrier's far wake in the air velocity (carrier.wake)
    packets: bool  # the launch stack as packets that shed foils (packets)

    @classmethod
    def of(cls, sc: Scenario) -> Terms:
        aero = sc.aero.enabled
        return cls(aero=aero, damping=aero and sc.aero.damping == "strip",
                   euler=sc.rotation.model == "euler", ground=sc.ground.enabled,
                   adaptive=sc.time.rtol is not None,
                   plate=aero and sc.aero.model == "quasi_steady",
                   interference=aero and sc.interference.enabled,
                   wake=aero and sc.carrier.wake.enabled,
                   packets=aero and sc.packets.enabled)

    def switches(self) -> dict[str, int]:
        """The switches the step kernels read at run time: ``<term>_on`` = 0 or 1, members of
        their parameters (``kernels.dynamics.ChaffFields.params``)."""
        return {f"{f.name}_on": int(getattr(self, f.name)) for f in fields(self)
                if f.name not in NOT_SWITCHES}
