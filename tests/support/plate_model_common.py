"""What the plate_model tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

import numpy as np

A, B = 0.025, 0.030  # the shipped foil's sides (m)


PLATE = ("aero.preset=physical", "ground.enabled=false",
         "carrier.mach=null", "carrier.speed_m_s=0.0", "launcher.speed_m_s=0.0",
         "launcher.speed_dispersion_m_s=0.0")


def disk_radius() -> float:
    return np.sqrt(A * B / np.pi)
