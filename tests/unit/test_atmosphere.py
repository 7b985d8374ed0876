"""ISA against the published ICAO Standard Atmosphere table (ICAO Doc 7488/3,
geopotential altitude; same values as the U.S. Standard Atmosphere 1976)."""

import math

import pytest

from taichi_chaff.physics.atmosphere import isa

# altitude m: (T K, p Pa, rho kg/m^3, a m/s).
# Tables print 6 significant figures for p and rho, 0.01 K and 0.01 m/s.
ICAO_TABLE = {
    0.0: (288.15, 101325.0, 1.22500, 340.29),
    1000.0: (281.65, 89874.6, 1.11164, 336.43),
    5000.0: (255.65, 54019.9, 0.736116, 320.53),
    11000.0: (216.65, 22632.0, 0.363918, 295.07),
    15000.0: (216.65, 12044.6, 0.193674, 295.07),
    20000.0: (216.65, 5474.89, 0.0880349, 295.07),
}


T_TOL_K = 0.005  # half of the last printed digit


A_TOL_M_S = 0.005


REL_TOL = 1e-5  # a few units of the 6th significant figure


@pytest.mark.parametrize("altitude_m", sorted(ICAO_TABLE))
def test_icao_table(altitude_m):
    t, p, rho, a = ICAO_TABLE[altitude_m]
    atm = isa(altitude_m)
    assert atm.temperature_k == pytest.approx(t, abs=T_TOL_K)
    assert atm.pressure_pa == pytest.approx(p, rel=REL_TOL)
    assert atm.density_kg_m3 == pytest.approx(rho, rel=REL_TOL)
    assert atm.sound_speed_m_s == pytest.approx(a, abs=A_TOL_M_S)


def test_lower_bound_on_troposphere_lapse():
    # -500 m is inside the constant-lapse layer: T = 288.15 + 0.0065 * 500
    atm = isa(-500.0)
    assert atm.temperature_k == pytest.approx(291.40, abs=T_TOL_K)
    assert atm.pressure_pa > 101325.0


def test_continuous_at_tropopause():
    below, above = isa(11000.0 - 1e-6), isa(11000.0 + 1e-6)
    assert below.pressure_pa == pytest.approx(above.pressure_pa, rel=1e-9)
    assert below.temperature_k == pytest.approx(above.temperature_k, abs=1e-6)


def test_temperature_offset_at_constant_pressure():
    std, hot = isa(3000.0), isa(3000.0, temperature_offset_k=15.0)
    assert hot.pressure_pa == std.pressure_pa
    assert hot.temperature_k == pytest.approx(std.temperature_k + 15.0)
    assert hot.density_kg_m3 == pytest.approx(
        std.density_kg_m3 * std.temperature_k / hot.temperature_k
    )
    assert hot.sound_speed_m_s == pytest.approx(
        std.sound_speed_m_s * math.sqrt(hot.temperature_k / std.temperature_k)
    )


def test_frozen():
    with pytest.raises(AttributeError):
        isa(0.0).pressure_pa = 0.0


@pytest.mark.parametrize("altitude_m", [-500.1, 20000.1, float("nan"), float("inf")])
def test_out_of_range(altitude_m):
    with pytest.raises(ValueError) as info:
        isa(altitude_m)
    assert "\n" not in str(info.value)
