"""The typed runtime: types of the precision, one owner per field set, no silent reset;
and the observer seam of the driver."""

from __future__ import annotations

import gc

import numpy as np
import pytest
import taichi as ti

from taichi_chaff import runtime
from taichi_chaff.driver import observers
from taichi_chaff.driver.runner import run
from taichi_chaff.physics.solver import Simulation
from taichi_chaff.scenario.load import load_scenario

SMALL = ["cameras=[]", "chaff.count=64", "interference.enabled=true", "time.duration_s=0.01",
         "time.output_interval_s=0.005"]


def _sim(*extra):
    return Simulation(load_scenario(None, [*SMALL, *extra]))


@pytest.mark.parametrize("precision, dtype", [("f64", ti.f64), ("f32", ti.f32)])
def test_runtime_types_follow_the_precision(precision, dtype):
    gc.collect()
    rt = runtime.init("cpu", precision, None)
    assert rt.float == dtype
    assert rt.vec3.dtype == dtype and rt.mat3.dtype == dtype
    assert rt.struct(x=float, n=ti.i32).members["x"] == dtype
    sim = _sim(f"numerics.precision={precision}")
    assert sim.fields.pos.dtype == dtype
    assert sim.state().pos.dtype == rt.np_float
    sim.close()


def test_two_live_simulations_do_not_share_fields():
    a, b = _sim(), _sim("seed=2")
    assert a.fields is not b.fields and a.grid is not b.grid
    pa = a.state().pos.copy()
    b.advance(20)  # must not move a's chaffs
    np.testing.assert_array_equal(a.state().pos, pa)
    a.advance(20)
    assert not np.array_equal(a.state().pos, b.state().pos)


def test_a_closed_simulations_fields_go_to_the_next_owner():
    a = _sim()
    fields = a.fields
    a.close()
    b = _sim()
    assert b.fields is fields  # reused: its kernels are compiled already
    c = _sim()
    assert c.fields is not fields


def test_collected_simulation_gives_its_fields_back():
    a = _sim()
    fields = a.fields
    del a
    gc.collect()
    assert _sim().fields is fields


def test_restart_with_other_settings_refused_while_objects_live():
    sim = _sim()
    with pytest.raises(runtime.RuntimeInUse, match="precision=f64"):
        runtime.init("cpu", "f32", None)
    sim.advance(1)  # still valid: nothing was reset
    sim.close()
    del sim
    assert runtime.init("cpu", "f32", None).precision == "f32"
    assert runtime.init("cpu", "f64", None).precision == "f64"


def test_a_new_output_is_one_observer_class(tmp_path):
    """An Output subclass is made, observed at its steps and closed with no other change."""
    seen = []

    class Centroids(observers.Output):
        def __init__(self, run):
            self.out = run.out / "centroids.csv"
            self.steps = run.schedule.outputs
            self.fh = open(self.out, "w", encoding="utf-8")

        def observe(self, step, t, state):
            seen.append(step)
            self.fh.write(f"{t:.4f},{state.pos[:, 0].mean():.6f}\n")

        def close(self, interrupted):
            self.fh.close()

    try:
        res = run(None, out_dir=tmp_path / "r", overrides=SMALL, plots=False)
    finally:
        observers.Output.registry.remove(Centroids)
    assert seen == [0, 100, 200]  # the output steps of 0.005 s at dt = 5e-5 s
    rows = np.loadtxt(tmp_path / "r" / "centroids.csv", delimiter=",")
    np.testing.assert_allclose(rows[:, 0], res.times)
    np.testing.assert_allclose(rows[:, 1], res.extents["cx"], atol=1e-6)


def test_renderer_honours_the_precision():
    """The same cloud through the same camera in f64 and f32: f32 fields, and counts
    within one count of f64 (rounding; the noise is keyed by the seed, the same in
    both), with the same total signal to 1e-5."""
    from taichi_chaff.physics.launcher import initial_cloud
    from taichi_chaff.render.renderer import render_frames

    frames = {}
    for precision in ("f64", "f32"):
        gc.collect()
        sc = load_scenario(None, ["chaff.count=500",
                                  f"numerics.precision={precision}"])
        st = initial_cloud(sc)
        st.pos = st.pos + np.random.default_rng(3).normal(0.0, 3.0, st.pos.shape)  # separate foils
        frames[precision] = render_frames(sc, st, 0.5, cameras=[0])["imager_1"].astype(np.int64)
        gc.collect()
    a, b = frames["f64"], frames["f32"]
    assert a.max() > a.min() + 50  # the foils show
    assert np.abs(a - b).max() <= 1
    np.testing.assert_allclose(b.sum(), a.sum(), rtol=1e-5)
