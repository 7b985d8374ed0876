"""bench --compile: a run's kernel variants and first launches, on an empty cache and again."""

from __future__ import annotations

from taichi_chaff.bench.compile import bench_compile

TINY = ["--set", "chaff.count=8", "--set", "aero.enabled=false", "--set", "time.duration_s=0.05",
        "--set", "cameras=[]"]
# the aerodynamics on, the plate model, no ground, Euler's equations
OTHER_TERMS = ["--set", "aero.enabled=true", "--set", "interference.enabled=false", "--set",
               "aero.preset=physical", "--set", "ground.enabled=false", "--set", "rotation.model=euler"]


def test_a_warm_cache_compiles_nothing_at_any_count_of_a_class_or_terms(capsys):
    report = bench_compile(plan={"tiny": [("cold", TINY), ("warm", TINY + ["--set", "chaff.count=9"]),
                                          ("again", TINY), ("terms", TINY + OTHER_TERMS)]})
    cold, other, warm, terms = (report["runs"][k] for k in ("cold", "warm", "again", "terms"))
    # the same variants are built each time (the step's among them), but only the first
    # run compiles them into the cache: another chaff count of the same capacity class
    # (kernels.dynamics.capacity) finds them there
    assert cold["variants"] == other["variants"] == warm["variants"] > 0
    assert "step" in cold["first_launch_s"]
    assert cold["cache_files_added"] > 0 and other["cache_files_added"] == warm["cache_files_added"] == 0
    # the terms are read at run time (physics/terms.py): other terms, the same kernels
    assert terms["variants"] == cold["variants"] and terms["cache_files_added"] == 0
    assert capsys.readouterr().out.startswith("{")
