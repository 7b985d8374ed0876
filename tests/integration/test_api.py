"""The public Python API: docs/api.md's examples run; a run directory opened with
``open_run`` is the result the run returned; tables and figures; ``help`` lists the
public names only; the functions are quiet."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from api_common import BLOCKS

import taichi_chaff
from taichi_chaff.scenario.load import load_scenario


@pytest.mark.parametrize("k", range(len(BLOCKS)))
def test_the_examples_of_api_md_run(k, capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    exec(compile(BLOCKS[k], f"docs/api.md example {k + 1}", "exec"), {})
    assert "Traceback" not in capsys.readouterr().err


def test_open_run_gives_the_result_the_run_returned(default_run):
    res, out = default_run
    again = taichi_chaff.open_run(out)
    assert again.config == res.config and again.provenance == res.provenance
    assert again.provenance["interrupted"] is False and again.run_dir == out
    for c in res.extents:
        assert np.array_equal(again.extents[c], res.extents[c]), c
    assert set(again.intensity) == set(res.intensity) == {"cam"}
    for c in res.intensity["cam"]:
        assert np.array_equal(again.intensity["cam"][c], res.intensity["cam"][c])
    assert again.frames == res.frames
    assert len(res.frames["cam"]) == 10 + 11  # the 0.1 s lead-in and 0-0.1 s, at 100 Hz
    assert all(p.is_file() for p in res.frames["cam"])
    # snapshots.h5 has the output times and the frame times; the result kept the output times
    kept = {round(t, 9): s for t, s in zip(res.snapshot_times, res.snapshots)}
    assert len(kept) == len(res.times) == 3
    read = {round(t, 9): s for t, s in zip(again.snapshot_times, again.snapshots)}
    assert set(kept) <= set(read) and len(read) == 11
    for t, s in kept.items():
        assert np.array_equal(read[t].pos, s.pos) and np.array_equal(read[t].grounded, s.grounded)
        assert np.allclose(read[t].triad(), s.triad(), atol=1e-12)


def test_a_result_without_snapshots_says_so():
    res = taichi_chaff.run(None, keep_snapshots=False,
                           overrides=["chaff.count=10", "time.duration_s=0.05", "cameras=[]"])
    with pytest.raises(taichi_chaff.ConfigError, match="no snapshots"):
        res.plot_cloud(0.0)


@pytest.mark.filterwarnings("ignore::taichi_chaff.RunWarning")  # 4 members: a rough band
def test_shipped_names_and_quiet(capsys):
    small = ["chaff.count=10", "time.duration_s=0.02", "time.output_interval_s=0.01",
             "interference.enabled=false", "cameras=[]"]
    res = taichi_chaff.run("aircraft_0p8ma", overrides=small)
    assert res.scenario.carrier.mach == 0.8 and res.scenario.name != load_scenario(None).name
    pred = taichi_chaff.predict("sled_0p7ma", members=4, overrides=small)
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err == ""
    ds = pred.to_xarray()
    assert list(ds["quantile"].values) == [0.05, 0.25, 0.5, 0.75, 0.95]
    top = np.quantile(pred.values["x_len"], 0.95, axis=0)
    assert np.array_equal(ds["x_len"].sel(quantile=0.95).values, top)
    assert ds["x_len_members"].shape == (4, 3)


def test_open_run_reads_the_former_span_names(default_run, tmp_path):
    """A run directory whose extents.csv names the 1-99 % spans ``x_p98``... (their former
    names) opens with them under ``x_span_1_99``..., values unchanged, and plots."""
    from taichi_chaff.plots.run import run_extents_plot

    old = tmp_path / "old"
    shutil.copytree(default_run[1], old)
    header, body = (old / "extents.csv").read_text().split("\n", 1)
    assert "x_span_1_99" in header
    (old / "extents.csv").write_text(header.replace("_span_1_99", "_p98") + "\n" + body)
    new, former = taichi_chaff.open_run(default_run[1]), taichi_chaff.open_run(old)
    assert list(former.extents) == list(new.extents)
    for name, values in new.extents.items():
        assert np.array_equal(former.extents[name], values), name
    assert run_extents_plot(old).stat().st_size > 0
