"""Host-side tests of the subject of tests/integration/test_aero.py."""

import math
from importlib.resources import files

import numpy as np
import pytest

from taichi_chaff.errors import ConfigError
from taichi_chaff.physics.aero import (
    COLUMNS,
    AeroTable,
    AeroTableError,
    build_default_table,
    default_table_path,
    load_table,
    prandtl_glauert_ratio,
    scenario_table,
    write_table,
)
from taichi_chaff.scenario.load import default_scenario_path, load_scenario
from taichi_chaff.scenario.schema import Aero

from helpers import scenario

# Table 1 of the paper (Ma 0.6, sideslip 90 deg, chord 30 mm):
# alpha_deg: (cx_num, cx_exp, cy_num, cy_exp, xF_num_m, xF_exp_m)
TABLE1 = {
    20: (0.283, 0.304, 0.789, 0.809, 0.00401, 0.00415),
    30: (0.602, 0.641, 1.002, 1.100, 0.00381, 0.00379),
    45: (0.774, 0.823, 0.777, 0.817, 0.00446, 0.00462),
    60: (1.042, 1.121, 0.626, 0.647, 0.00721, 0.00749),
    80: (1.282, 1.322, 0.231, 0.222, 0.01567, 0.01703),
}


CHORD_M = 0.030


CY_MAX_EXP = 1.1569  # paper text, wind tunnel, at the 32.5 deg stall


CX0 = 0.010  # edge-on drag of the construction (docs/aero_table.md)


# The constants of the construction as docs/aero_table.md gives them.
CONSTANTS = {"cx0": CX0, "alpha_stall_deg": 32.5, "cy_max": CY_MAX_EXP, "xf_c_zero_alpha": 0.25,
             "xf_c_broadside": 0.5, "sideslip0_gain": 0.05, "mach_pg_max": 0.8}


TABLE1_REL_TOL = 0.01  # reproduction of Table 1 by lookup(0.6, alpha, 90)


@pytest.fixture(scope="module")
def default():
    return build_default_table()


def test_table1_transcription():
    text = (files("taichi_chaff.data") / "paper" / "table1.csv").read_text()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert lines[0].startswith("#") and "Table 1, Ma 0.6, sideslip 90 deg, chord 30 mm" in lines[0]
    assert lines[1] == "alpha_deg,cx_num,cx_exp,cy_num,cy_exp,xF_num_m,xF_exp_m"
    rows = {int(float(r.split(",")[0])): tuple(float(x) for x in r.split(",")[1:]) for r in lines[2:]}
    assert rows == TABLE1


@pytest.mark.parametrize("source, col", [("exp", 1), ("num", 0)])
def test_table1_reproduced(source, col):
    table = build_default_table(source)
    for alpha, row in TABLE1.items():
        cx, cy, xf_c = table.lookup(0.6, alpha, 90.0)
        assert cx == pytest.approx(row[col], rel=TABLE1_REL_TOL)
        assert cy == pytest.approx(row[2 + col], rel=TABLE1_REL_TOL)
        assert xf_c * CHORD_M == pytest.approx(row[4 + col], rel=TABLE1_REL_TOL)


def test_flat_plate_law_holds_in_the_table_at_20_deg():
    """The constructed table's cx at 20 deg is the flat-plate law cx0 + cy tan(alpha) on its
    own cy (a force normal to the plate), within 0.01."""
    cx, cy, _ = build_default_table("exp").lookup(0.6, 20.0, 90.0)
    assert cx == pytest.approx(CX0 + cy * math.tan(math.radians(20.0)), abs=0.01)


def test_stall(default):
    alpha = np.linspace(0.0, 90.0, 3601)
    _, cy, _ = default.lookup(0.6, alpha, 90.0)
    assert alpha[np.argmax(cy)] == pytest.approx(32.5)
    assert cy.max() == pytest.approx(CY_MAX_EXP, rel=0.01)


def test_stall_num_variant():
    alpha = np.linspace(0.0, 90.0, 3601)
    _, cy, _ = build_default_table("num").lookup(0.6, alpha, 90.0)
    assert alpha[np.argmax(cy)] == pytest.approx(32.5)
    assert cy.max() == pytest.approx(CY_MAX_EXP * 1.002 / 1.100, rel=1e-9)


def test_flat_plate_ends(default):
    a = default.alpha_deg
    cx, cy, _ = default.lookup(0.6, a, 90.0)
    low, high = a < 20.0, a > 80.0
    np.testing.assert_allclose(cx[low], CX0 + cy[low] * np.tan(np.radians(a[low])), rtol=1e-12)
    r80 = math.radians(80.0)
    cn80 = 0.222 * math.cos(r80) + 1.322 * math.sin(r80)
    np.testing.assert_allclose(cx[high], cn80 * np.sin(np.radians(a[high])), rtol=1e-12)
    np.testing.assert_allclose(cy[high], cn80 * np.cos(np.radians(a[high])), rtol=1e-12, atol=1e-15)


def test_sideslip_0_slightly_larger(default):
    a = default.alpha_deg
    inner = (a > 0) & (a < 90)
    c0 = np.stack(default.lookup(0.6, a, 0.0)[:2])
    c90 = np.stack(default.lookup(0.6, a, 90.0)[:2])
    assert np.all(c0[:, inner] > c90[:, inner])
    assert np.all(c0[:, inner] <= 1.05 * c90[:, inner] + 1e-12)  # at most f(0) = 1.05
    _, cy0, _ = default.lookup(0.6, np.linspace(0, 90, 901), 0.0)
    assert cy0.max() > CY_MAX_EXP
    # monotone in sideslip between the two ends
    cy_s = default.cy[:, (a > 0) & (a < 90), :]
    assert np.all(np.diff(cy_s, axis=2) <= 1e-12)


def test_broadside_independent_of_sideslip(default):
    j = np.flatnonzero(default.alpha_deg == 90.0)[0]
    for c in (default.cx, default.cy, default.xf_c):
        np.testing.assert_allclose(c[:, j, :], np.broadcast_to(c[:, j, :1], c[:, j, :].shape),
                                   rtol=0, atol=1e-12)
    np.testing.assert_allclose(default.cy[:, j, :], 0.0, atol=1e-12)


def test_zero_incidence(default):
    j = np.flatnonzero(default.alpha_deg == 0.0)[0]
    np.testing.assert_array_equal(default.cy[:, j, :], 0.0)
    np.testing.assert_allclose(default.cx[:, j, :], CX0, rtol=1e-12)
    np.testing.assert_allclose(default.xf_c[:, j, :], 0.25, rtol=1e-12)


def test_continuity_at_reference_mach(default):
    i = np.flatnonzero(default.mach == 0.6)[0]
    assert np.all(np.diff(default.alpha_deg) == 2.5)
    for c in (default.cx, default.cy, default.xf_c):
        assert np.abs(np.diff(c[i], axis=0)).max() <= 0.15


def test_default_is_mach_independent(default):
    """aero.mach_scaling = none: Table 1's Ma 0.6 coefficients at every Mach number."""
    for c in (default.cx, default.cy, default.xf_c):
        np.testing.assert_array_equal(c, np.broadcast_to(c[:1], c.shape))


def test_mach_scaling_is_prandtl_glauert(default):
    pg = build_default_table(aero=Aero(mach_scaling="prandtl_glauert"))
    i6 = np.flatnonzero(pg.mach == 0.6)[0]
    k = prandtl_glauert_ratio(pg.mach)[:, None, None]
    np.testing.assert_allclose(pg.cy, k * default.cy, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(pg.cx - CX0, k * (default.cx - CX0), rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(pg.xf_c, default.xf_c)
    np.testing.assert_array_equal(pg.cy[i6], default.cy[i6])
    assert prandtl_glauert_ratio(0.6) == pytest.approx(1.0)
    assert prandtl_glauert_ratio(1.2) == prandtl_glauert_ratio(0.8) == pytest.approx(0.8 / 0.6)


def test_scenario_table_picks_the_mach_scaling():
    shipped = scenario_table(scenario().aero)
    pg = scenario_table(scenario("aero.mach_scaling=prandtl_glauert").aero)
    _, cy0, _ = shipped.lookup(0.8, 30.0, 90.0)
    _, cy1, _ = pg.lookup(0.8, 30.0, 90.0)
    assert cy1 / cy0 == pytest.approx(float(prandtl_glauert_ratio(0.8)), rel=1e-9)


def test_physical_ranges(default):
    assert np.all(default.cx >= CX0 - 1e-12)
    assert np.all(default.cy >= 0.0)
    assert np.all((default.xf_c >= 0.0) & (default.xf_c <= 1.0))


def test_axes(default):
    np.testing.assert_allclose(default.mach, np.arange(1, 13) / 10)
    assert 0.6 in default.mach and 32.5 in default.alpha_deg
    np.testing.assert_array_equal(default.sideslip_deg, [0, 15, 30, 45, 60, 75, 90])


def test_shipped_default_equals_fresh_build(default):
    shipped = load_table()
    assert shipped.source == "default"
    assert default_table_path().is_file()
    for name in ("mach", "alpha_deg", "sideslip_deg", "cx", "cy", "xf_c"):
        np.testing.assert_allclose(getattr(shipped, name), getattr(default, name), rtol=0, atol=1e-9)


def test_lookup_broadcast_and_clamp(default):
    cx, cy, xf_c = default.lookup(np.array([0.3, 0.5])[:, None], np.array([10.0, 20.0, 30.0]), 45.0)
    assert cx.shape == cy.shape == xf_c.shape == (2, 3)
    clamped = default.lookup(2.0, 95.0, -10.0)
    edge = default.lookup(1.2, 90.0, 0.0)
    for c, e in zip(clamped, edge):
        assert c.shape == () and c == e
    # trilinear between nodes
    lo, hi = default.lookup(0.6, [30.0, 32.5], 90.0)[1]
    assert default.lookup(0.6, 31.25, 90.0)[1] == pytest.approx(0.5 * (lo + hi))


def test_uniform_matches_lookup(default):
    u = default.uniform()
    assert u.values.dtype == np.float64
    assert u.values.shape == (56, 91, 19, 3)
    assert u.origin == (0.1, 0.0, 0.0)
    np.testing.assert_allclose(u.step, (0.02, 1.0, 5.0))
    n = np.array(u.values.shape[:3]) - 1
    np.testing.assert_allclose(np.array(u.origin) + n * np.array(u.step), (1.2, 90.0, 90.0))
    axes = [o + s * np.arange(k) for o, s, k in zip(u.origin, u.step, u.values.shape[:3])]
    expected = np.stack(default.lookup(*np.meshgrid(*axes, indexing="ij")), axis=-1)
    np.testing.assert_allclose(u.values, expected, rtol=0, atol=1e-12)


def test_uniform_step_not_dividing_span(default):
    u = default.uniform(d_mach=0.3, d_alpha=7.0, d_sideslip=100.0)
    assert u.values.shape[:3] == (5, 14, 2)  # round(1.1/0.3)+1, round(90/7)+1, at least 2
    assert u.origin[0] + 4 * u.step[0] == pytest.approx(1.2)
    with pytest.raises(ValueError):
        default.uniform(d_alpha=0.0)


def _small_table(source="user"):
    mach = np.array([0.2, 0.5, 0.9])
    alpha = np.array([0.0, 45.0, 90.0])
    sideslip = np.array([0.0, 90.0])
    m, a, s = np.meshgrid(mach, alpha, sideslip, indexing="ij")
    return AeroTable(mach=mach, alpha_deg=alpha, sideslip_deg=sideslip,
                     cx=0.02 + np.sin(np.radians(a)) * (1 + m / 3 + s / 900),
                     cy=np.sin(np.radians(2 * a)) / 3.0 + m * 1e-3,
                     xf_c=0.25 + a / 360.0, source=source)


def test_user_table_round_trip(tmp_path):
    table = _small_table()
    path = tmp_path / "user.csv"
    write_table(table, path)
    assert path.read_text().startswith("#")
    back = load_table(path)
    assert back.source == str(path)
    for name in ("mach", "alpha_deg", "sideslip_deg", "cx", "cy", "xf_c"):
        np.testing.assert_array_equal(getattr(back, name), getattr(table, name))
    # any row order is accepted
    lines = path.read_text().splitlines()
    header_at = lines.index(",".join(COLUMNS))
    shuffled = tmp_path / "shuffled.csv"
    shuffled.write_text("\n".join(lines[: header_at + 1] + lines[:header_at:-1]) + "\n")
    np.testing.assert_array_equal(load_table(shuffled).cx, table.cx)


def _write_rows(tmp_path, edit):
    """Write the small table, apply ``edit`` to its list of lines, return the path."""
    path = tmp_path / "bad.csv"
    write_table(_small_table(), path)
    lines = path.read_text().splitlines()
    path.write_text("\n".join(edit(lines)) + "\n")
    return path


def _first_data(lines):
    return lines.index(",".join(COLUMNS)) + 1


def _set_field(lines, column, value, row=0):
    i = _first_data(lines) + row
    fields = lines[i].split(",")
    fields[COLUMNS.index(column)] = value
    return lines[:i] + [",".join(fields)] + lines[i + 1:]


def _map_column(lines, column, old, new):
    c = COLUMNS.index(column)
    out = lines[: _first_data(lines)]
    for line in lines[len(out):]:
        fields = line.split(",")
        fields[c] = new if fields[c] == old else fields[c]
        out.append(",".join(fields))
    return out


BAD_TABLES = {
    "bad header": (lambda ls: [l.replace("xf_c", "xf") for l in ls], "header"),
    "nan": (lambda ls: _set_field(ls, "cy", "nan", row=3), "cy = nan, must be finite"),
    "text": (lambda ls: _set_field(ls, "cx", "abc"), "cannot parse cx"),
    "field count": (lambda ls: ls[:-1] + [ls[-1] + ",1"], "expected 6 fields"),
    "missing point": (lambda ls: ls[:-1], "missing grid point mach=0.9 alpha=90 sideslip=90"),
    "duplicate": (lambda ls: ls + [ls[-1]], "duplicate grid point mach=0.9 alpha=90 sideslip=90"),
    "xf_c above 1": (lambda ls: _set_field(ls, "xf_c", "1.5", row=2), "xf_c = 1.5, must be in [0, 1]"),
    "xf_c below 0": (lambda ls: _set_field(ls, "xf_c", "-0.1"), "xf_c = -0.1, must be in [0, 1]"),
    "cx negative": (lambda ls: _set_field(ls, "cx", "-0.5"), "cx = -0.5, must be >= 0"),
    "mach zero": (lambda ls: _map_column(ls, "mach", "0.2", "0.0"), "mach = 0, must be > 0"),
    "alpha short of 90": (lambda ls: _map_column(ls, "alpha_deg", "90.0", "80.0"),
                          "alpha axis spans 0..80 deg"),
    "sideslip short of 90": (lambda ls: _map_column(ls, "sideslip_deg", "90.0", "60.0"),
                             "sideslip axis spans 0..60 deg"),
    "one mach": (lambda ls: [l for l in ls if not l.startswith(("0.5,", "0.9,"))],
                 "mach axis has 1 value"),
    "no rows": (lambda ls: ls[: _first_data(ls)], "no data rows"),
}


@pytest.mark.parametrize("case", sorted(BAD_TABLES))
def test_invalid_tables(tmp_path, case):
    edit, expected = BAD_TABLES[case]
    path = _write_rows(tmp_path, edit)
    with pytest.raises(AeroTableError) as info:
        load_table(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"aero table {path}: ")
    assert expected in message


def test_missing_file(tmp_path):
    path = tmp_path / "nope.csv"
    with pytest.raises(AeroTableError, match="file not found") as info:
        load_table(path)
    assert str(path) in str(info.value)
    assert isinstance(info.value, ValueError)


def test_empty_file(tmp_path):
    path = tmp_path / "empty.csv"
    path.write_text("# only a comment\n")
    with pytest.raises(AeroTableError, match="header"):
        load_table(path)


def test_build_source_checked():
    with pytest.raises(ValueError):
        build_default_table("cfd")


def test_default_constants_give_the_shipped_table(default):
    explicit = build_default_table(aero=Aero(**CONSTANTS))
    shipped = load_table()
    for name in ("mach", "alpha_deg", "sideslip_deg", "cx", "cy", "xf_c"):
        np.testing.assert_array_equal(getattr(explicit, name), getattr(default, name))
        np.testing.assert_array_equal(getattr(shipped, name), getattr(default, name))
    for name in ("sled_0p7ma.yaml", "aircraft_0p8ma.yaml"):
        aero = load_scenario(default_scenario_path().with_name(name)).aero
        assert aero.changed_table_options() == []
        assert scenario_table(aero).source == "default"  # the shipped CSV


def test_cx0_changes_only_cx(default):
    d = 0.002
    table = build_default_table(aero=Aero(cx0=CX0 + d))
    assert table.source == f"default cx0={CX0 + d!r}"
    np.testing.assert_array_equal(table.cy, default.cy)
    np.testing.assert_array_equal(table.xf_c, default.xf_c)
    np.testing.assert_allclose(table.cx[:, 0, :], CX0 + d, rtol=1e-12)
    # From the 30 deg point on, the reference curve is unchanged (PCHIP is local), so cx
    # moves only by the share of cx0 that the sideslip factor leaves: (1 - gain) d.
    a, s = default.alpha_deg, default.sideslip_deg
    f = 1.0 + 0.05 * np.cos(np.radians(a[a >= 30.0])) ** 2
    gain = f[:, None] + (1.0 - f[:, None]) * np.sin(np.radians(s))[None, :] ** 2
    np.testing.assert_allclose(table.cx[:, a >= 30.0] - default.cx[:, a >= 30.0],
                               np.broadcast_to((1.0 - gain) * d, table.cx[:, a >= 30.0].shape),
                               rtol=1e-9, atol=1e-15)
    assert np.all(table.cx[:, (a > 0) & (a < 20)] > default.cx[:, (a > 0) & (a < 20)])
    from_scenario = scenario_table(scenario(f"aero.cx0={CX0 + d!r}").aero)
    np.testing.assert_array_equal(from_scenario.cx, table.cx)


def test_table_constants_checked():
    for bad in ({"alpha_stall_deg": 30.0}, {"cx0": -0.01}, {"mach_pg_max": 1.0},
                {"mach_scaling": "karman_tsien"}):
        with pytest.raises(ValueError):
            Aero(**bad)
    with pytest.raises(ConfigError, match="aero: cx0 applies to the constructed default table"):
        load_scenario(None, [f"aero.table={default_table_path()}", "aero.cx0=0.011"])
