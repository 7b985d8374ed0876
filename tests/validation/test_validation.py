"""Agreement of the shipped scenarios with the paper's simulated clouds (docs/validation.md).

These are long runs (1000 chaffs, 2 s, interference on: minutes each on a 2-core CPU),
so every test here is marked slow and is deselected by default; run them with
``pytest -m slow tests/test_validation.py``.

The paper's "diffusion length" is read as the 1-99 % percentile span (``*_span_1_99``);
the full (max - min) extent is checked with its own, wider tolerances. The sled
is compared without its ground plane, as the paper's simulation ran. The tolerances
are the agreement achieved with the scenarios' seed (1), plus a margin for the
seed-to-seed spread measured over seeds 1-5 (docs/validation.md)."""

from __future__ import annotations

import pytest

from taichi_chaff.driver.runner import run
from taichi_chaff.scenario.load import default_scenario_path
from taichi_chaff.validation.report import read

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def shipped():
    """shipped(name, *overrides): the run of a shipped scenario, made once for this module."""
    runs = {}

    def get(name: str, *overrides: str):
        key = (name, overrides)
        if key not in runs:
            path = default_scenario_path().parent / name
            runs[key] = run(path, overrides=["output.snapshots=false", *overrides],
                            keep_snapshots=False, plots=False)
        return runs[key]

    return get


def _rel(ours: float, ref: float) -> float:
    return (ours - ref) / ref


# Table 4 "Simulation results", 1-99 % span: every time, every axis. Achieved with the
# second-order adaptive step (docs/model.md, "Time stepping"): 14.0 % with seed 1 (Z at
# 1.5 s), at most 14.0 % with seeds 1-5.
SLED_TOL = 0.20


# Full extent, set by the few farthest foils: with seed 1 X +20.3 %, Y +16.4 % (both at
# 1.5-2 s), Z +33.5 % (0.2 s); with seeds 1-5 X up to +25.2 %, Y +22.4 %, Z +33.5 %.
# (The first-order step gave seed 1 X, Y within 17.3 %, Z +32.1 %; its numerical damping
# shortened the farthest gliders.)
SLED_TOL_FULL = {"x": 0.27, "y": 0.27, "z": 0.38}


# Sec. 5.1, 1-99 % span: every time, both axes. Achieved with seed 1: 11.2 % (X at
# 2 s); at most 16.5 % with seeds 1-5 (X at 0.05 s), 12 % for the 5-seed mean.
AIRCRAFT_TOL = 0.20


# Full extent at 0.5 s and 2 s: seed 1 at most +26.4 % (Z at 0.5 s). At 0.05 s the
# few foils that leave the stack first make it 1.47x (X) and 1.56x (Z) the paper's
# (seed 1; up to 1.83x with seeds 1-5): only bounded.
AIRCRAFT_TOL_FULL = 0.35


AIRCRAFT_EARLY_FULL_MAX = 2.0


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_sled_matches_table4_simulation(shipped, axis):
    res = shipped("sled_0p7ma.yaml", "ground.enabled=false")
    for r in read("table4_sim.csv"):
        e, ref = res.at(float(r["t_s"])), float(r[f"{axis}_len_m"])
        assert abs(_rel(e[f"{axis}_span_1_99"], ref)) < SLED_TOL, (axis, float(r["t_s"]), e, ref)
        assert abs(_rel(e[f"{axis}_len"], ref)) < SLED_TOL_FULL[axis], (axis, float(r["t_s"]), e, ref)


@pytest.mark.parametrize("axis", ["x", "z"])
def test_aircraft_matches_sec51(shipped, axis):
    res = shipped("aircraft_0p8ma.yaml")
    for r in read("sec51_extents.csv"):
        t, ref = float(r["t_s"]), float(r[f"{axis}_len_m"])
        e = res.at(t)
        assert abs(_rel(e[f"{axis}_span_1_99"], ref)) < AIRCRAFT_TOL, (axis, t, e, ref)
        if t < 0.1:
            assert 1.0 < e[f"{axis}_len"] / ref < AIRCRAFT_EARLY_FULL_MAX, (axis, t, e, ref)
        else:
            assert abs(_rel(e[f"{axis}_len"], ref)) < AIRCRAFT_TOL_FULL, (axis, t, e, ref)


def test_shipped_sled_keeps_its_ground(shipped):
    """The prediction scenario keeps the ground plane: chaffs land, Y stays bounded."""
    res = shipped("sled_0p7ma.yaml")
    late = res.at(2.0)
    assert late["grounded_frac"] > 0.2
    free = shipped("sled_0p7ma.yaml", "ground.enabled=false").at(2.0)
    assert late["y_len"] < free["y_len"]
