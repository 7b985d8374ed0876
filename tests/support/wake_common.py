"""What the wake tests of the tiers share (tests/unit, tests/integration, tests/validation)."""



DRAG_AREA = 0.6  # m^2, C_D A of a sled-sized bluff body


WAKE = ("carrier.wake.enabled=true", f"carrier.wake.drag_area_m2={DRAG_AREA}")
