"""Host-side tests of the subject of tests/integration/test_sweep.py."""

import time

import pytest
import xarray as xr
from sweep_common import TINY, VARY, cli_sweep

from taichi_chaff.ensembles.sweep import (
    Member,
    member_seed,
    merge,
    parse_vary,
    plan,
    sweep,
)
from taichi_chaff.errors import ConfigError, UserError
from taichi_chaff.scenario.load import load_scenario


def test_member_seeds_depend_on_master_and_index_only():
    assert member_seed(1, 3) == member_seed(1, 3)
    assert len({member_seed(1, i) for i in range(100)}) == 100
    assert member_seed(1, 0) != member_seed(2, 0)
    a = plan(load_scenario(TINY), [parse_vary(v) for v in VARY], seeds=3)
    assert [m.seed for m in a] == [member_seed(1, i) for i in range(6)]
    assert [m.overrides for m in a[:3]] == [("aero.damping_scale=1",)] * 3


def test_parse_vary_forms_and_errors():
    assert parse_vary("a.b=0:1:3") == ("a.b", [0.0, 0.5, 1.0])
    assert parse_vary("a.b=x,y") == ("a.b", ["x", "y"])
    for bad in ("a.b", "=1", "a.b=0:1:0", "a.b=0:x:2"):
        with pytest.raises(ConfigError):
            parse_vary(bad)
    with pytest.raises(ConfigError, match="chaff.nope"):
        plan(load_scenario(TINY), [parse_vary("chaff.nope=1,2")], seeds=1)


def test_unreachable_scheduler_is_one_line_within_seconds(tmp_path, capsys):
    start = time.monotonic()
    rc, err = cli_sweep(capsys, tmp_path / "s", "--vary", VARY[0], "--scheduler", "tcp://127.0.0.1:1")
    assert time.monotonic() - start < 10
    assert rc == 2 and len(err) == 1, err
    assert err[0].startswith("taichi-chaff: error: --scheduler tcp://127.0.0.1:1: ") and "5 s" in err[0]
    assert not (tmp_path / "s").exists()
    with pytest.raises(UserError, match="^connect_timeout = 0: must be a finite number > 0$"):
        sweep(TINY, VARY, out=tmp_path / "s", connect_timeout=0)


def test_merge_reads_member_tables_with_the_former_span_names(tmp_path):
    """A stopped sweep's member table that names the 1-99 % span ``x_p98`` (its former
    name) merges with the others under ``x_span_1_99``."""
    members = [Member(0, ("chaff.count=20",), 5), Member(1, ("chaff.count=30",), 6)]
    (tmp_path / "members").mkdir()
    (tmp_path / "members" / "00000.csv").write_text("t,x_p98\n0.0,1.5\n0.05,2.5\n")
    (tmp_path / "members" / "00001.csv").write_text("t,x_span_1_99\n0.0,3.5\n0.05,4.5\n")
    ds = xr.load_dataset(merge(tmp_path, members), engine="h5netcdf")
    assert list(ds.data_vars) == ["x_span_1_99"]
    assert ds["x_span_1_99"].values.tolist() == [[1.5, 2.5], [3.5, 4.5]]
    assert ds["chaff.count"].values.tolist() == [20, 30]
