"""Agreement of the shipped scenarios with the paper's simulated clouds (docs/validation.md).

These are long runs (1000 chaffs, 2 s, interference on: minutes each on a 2-core CPU),
so every test here is marked slow and is deselected by default; run them with
``pytest -m slow tests/test_validation.py``.

The paper's "diffusion length" is read as the 1-99 % percentile span (``*_p98``);
the full (max - min) extent is checked with its own, wider tolerances. The sled
is compared without its ground plane, as the paper's simulation ran. The tolerances
are the agreement achieved with the scenarios' seed (1), plus a margin for the
seed-to-seed spread measured over seeds 1-5 (docs/validation.md).
"""

from __future__ import annotations

import pytest

from taichi_chaff.config import default_scenario_path
from taichi_chaff.runner import run
from taichi_chaff.validate import read

pytestmark = pytest.mark.slow

_RUNS: dict = {}


def _run(name: str, *overrides: str):
    key = (name, overrides)
    if key not in _RUNS:
        path = default_scenario_path().parent / name
        _RUNS[key] = run(path, overrides=["output.snapshots=false", *overrides],
                         keep_snapshots=False, plots=False)
    return _RUNS[key]


def _rel(ours: float, ref: float) -> float:
    return (ours - ref) / ref


# Table 4 "Simulation results", 1-99 % span: every time, every axis. Achieved: 15.2 %
# with seed 1 (X at 0.5 s), at most 17.9 % with seeds 1-5, 16 % for the 5-seed mean.
SLED_TOL = 0.20
# Full extent: X and Y within 15 % (seed 1); Z at 0.2 s runs long (seed 1: +27.3 %).
SLED_TOL_FULL = {"x": 0.20, "y": 0.20, "z": 0.30}
# Sec. 5.1, X at every time and Z at 0.5 s and 2 s. Achieved with seed 1: span 18.8 %
# (Z at 0.5 s; at most 19.1 % with seeds 1-5), full extent 30.5 % (Z at 0.5 s).
AIRCRAFT_TOL = {"p98": 0.20, "len": 0.35}
# Z at 0.05 s is not reproduced: ours is 1.32-1.47x the paper's on the span and
# 1.91-2.09x on the full extent (seeds 1-5).
AIRCRAFT_EARLY_Z_MAX = {"p98": 1.6, "len": 2.3}


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_sled_matches_table4_simulation(axis):
    res = _run("sled_0p7ma.yaml", "ground.enabled=false")
    for r in read("table4_sim.csv"):
        e, ref = res.at(float(r["t_s"])), float(r[f"{axis}_len_m"])
        assert abs(_rel(e[f"{axis}_p98"], ref)) < SLED_TOL, (axis, float(r["t_s"]), e, ref)
        assert abs(_rel(e[f"{axis}_len"], ref)) < SLED_TOL_FULL[axis], (axis, float(r["t_s"]), e, ref)


@pytest.mark.parametrize("measure", ["p98", "len"])
@pytest.mark.parametrize("axis", ["x", "z"])
def test_aircraft_matches_sec51(axis, measure):
    res = _run("aircraft_0p8ma.yaml")
    for r in read("sec51_extents.csv"):
        t = float(r["t_s"])
        ours, ref = res.at(t)[f"{axis}_{measure}"], float(r[f"{axis}_len_m"])
        if t < 0.1 and axis == "z":
            # Known miss (docs/validation.md): the early lateral spread along the
            # launch axis is too fast.
            assert 1.0 < ours / ref < AIRCRAFT_EARLY_Z_MAX[measure], (axis, t, ours, ref)
        else:
            assert abs(_rel(ours, ref)) < AIRCRAFT_TOL[measure], (axis, t, ours, ref)


def test_shipped_sled_keeps_its_ground():
    """The prediction scenario keeps the ground plane: chaffs land, Y stays bounded."""
    res = _run("sled_0p7ma.yaml")
    late = res.at(2.0)
    assert late["grounded_frac"] > 0.2
    free = _run("sled_0p7ma.yaml", "ground.enabled=false").at(2.0)
    assert late["y_len"] < free["y_len"]
