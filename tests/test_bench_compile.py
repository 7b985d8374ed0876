"""bench --compile: a run's kernel variants and first launches, on an empty cache and again."""

from __future__ import annotations

from taichi_chaff.ops.bench_compile import bench_compile

TINY = ["--set", "chaff.count=8", "--set", "aero.enabled=false", "--set", "time.duration_s=0.05",
        "--set", "cameras=[]"]


def test_a_warm_cache_compiles_nothing(capsys):
    report = bench_compile(plan={"tiny": [("cold", TINY), ("warm", TINY + ["--set", "chaff.count=9"]),
                                          ("again", TINY)]})
    cold, warm = report["runs"]["cold"], report["runs"]["again"]
    # the same variants are built both times (the step's among them), but only the first
    # run compiles them into the cache
    assert cold["variants"] == warm["variants"] > 0 and "step" in cold["first_launch_s"]
    assert cold["cache_files_added"] > 0 and warm["cache_files_added"] == 0
    assert capsys.readouterr().out.startswith("{")
