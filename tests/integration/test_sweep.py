"""Sweeps: member seeds from (master, index); serial == LocalCluster; resume; a member
that fails is retried once, one that fails twice is named and the others kept; an
unreachable scheduler and Ctrl-C are one line each."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from sweep_common import TINY, TINY_SET, VARY, cli_sweep

from taichi_chaff.ensembles.sweep import (
    MembersFailed,
    member_seed,
    parse_vary,
    run_member,
    sweep,
)
from taichi_chaff.errors import ConfigError
from taichi_chaff.scenario.load import load_scenario


def members_done(out) -> list[str]:
    return sorted(p.name for p in (Path(out) / "members").glob("*.csv"))


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """TINY x VARY x 2 seeds, run serially."""
    return sweep(TINY, VARY, seeds=2, out=tmp_path_factory.mktemp("serial") / "s", workers=0,
                 progress=False)


def flaky_member(base, member, out, arch):
    """``run_member``, but member 1 raises once (marked by a file) and member 2's worker
    process dies every time (each try adds a line to a file)."""
    marker = Path(out).parent / "failed-1"
    if member.index == 1 and not marker.exists():
        marker.touch()
        raise RuntimeError("injected failure")
    if member.index == 2:
        with open(Path(out).parent / "tries-2", "a") as fh:
            fh.write("died\n")
        os._exit(1)
    return run_member(base, member, out, arch)


def test_local_cluster_equals_serial_retries_and_names_failures(serial, tmp_path, monkeypatch,
                                                                capsys):
    monkeypatch.setattr("taichi_chaff.ensembles.sweep.run_member", flaky_member)
    with pytest.raises(MembersFailed) as failure:
        sweep(TINY, VARY, seeds=2, out=tmp_path / "d", workers=2, progress=False)
    assert failure.value.failed == {2: "its worker process died"}
    assert capsys.readouterr().err.splitlines() == [
        f"sweep: member 2 (aero.damping_scale=4, seed {member_seed(1, 2)}) failed twice: "
        "its worker process died"]
    assert (tmp_path / "failed-1").exists()  # and member 1 was retried
    assert (tmp_path / "tries-2").read_text() == "died\n" * 2
    a, b = xr.load_dataset(serial / "sweep.nc"), xr.load_dataset(tmp_path / "d" / "sweep.nc")
    assert a.sizes["member"] == 4 and list(b["member"].values) == [0, 1, 3]
    prov = json.loads((serial / "provenance.json").read_text())  # a whole sweep's
    assert prov["interrupted"] is False and (prov["members"], prov["members_done"]) == (4, 4)
    for var in a.data_vars:
        np.testing.assert_array_equal(a[var].values[[0, 1, 3]], b[var].values)
    np.testing.assert_array_equal(a["seed"].values[[0, 1, 3]], b["seed"].values)
    # Different seeds give different members; the varied value is recorded.
    assert not np.array_equal(a["x_len"].values[0], a["x_len"].values[1])
    assert list(a["aero.damping_scale"].values) == [1, 1, 4, 4]


def test_serial_resume_redoes_only_lost_members(serial, tmp_path):
    out = tmp_path / "s"
    sweep(TINY, VARY, seeds=2, out=out, workers=0, progress=False)
    members = sorted((out / "members").glob("*.csv"))
    kept = {p.name: p.stat().st_mtime_ns for p in members[:2]}
    for p in members[2:]:
        p.unlink()
    sweep(TINY, VARY, seeds=2, out=out, workers=0, progress=False)
    assert {p.name: p.stat().st_mtime_ns for p in sorted((out / "members").glob("*.csv"))[:2]} == kept
    a, c = xr.load_dataset(serial / "sweep.nc"), xr.load_dataset(out / "sweep.nc")
    for var in a.data_vars:
        np.testing.assert_array_equal(a[var].values, c[var].values)
    with pytest.raises(ConfigError, match="different sweep"):
        sweep(TINY, ["aero.damping_scale=1,5"], seeds=2, out=out, workers=0, progress=False)
    with pytest.raises(ConfigError, match="base scenario"):  # same members, another base
        sweep(TINY, VARY, seeds=2, out=out, workers=0, progress=False, overrides=["chaff.count=21"])


def test_set_applies_before_the_varied_values(serial, tmp_path, capsys):
    """TINY given by --set, and a --set of the varied key that the varied values replace:
    the same members as TINY's."""
    assert load_scenario(None, TINY_SET) == load_scenario(TINY)
    rc, err = cli_sweep(capsys, tmp_path / "s", "--set", "aero.damping_scale=9", "--seeds", "2",
                        "--vary", VARY[0], "--workers", "0")
    assert rc == 0 and err == []
    a, b = xr.load_dataset(serial / "sweep.nc"), xr.load_dataset(tmp_path / "s" / "sweep.nc")
    for var in a.data_vars:
        np.testing.assert_array_equal(a[var].values, b[var].values)


def test_serial_member_failing_twice_is_named_and_the_others_kept(tmp_path, monkeypatch, capsys):
    tries = []

    def failing(base, member, out, arch):  # member 1 fails once, member 2 always
        tries.append(member.index)
        if member.index == 2 or (member.index == 1 and tries.count(1) == 1):
            raise FloatingPointError(f"non-finite state\nin member {member.index}")
        return run_member(base, member, out, arch)

    monkeypatch.setattr("taichi_chaff.ensembles.sweep.run_member", failing)
    rc, err = cli_sweep(capsys, tmp_path / "s", "--vary", VARY[0], "--seeds", "2", "--workers", "0")
    assert tries == [0, 1, 1, 2, 2, 3]
    assert rc == 1 and len(err) == 2, err
    assert err[0] == (f"sweep: member 2 (aero.damping_scale=4, seed {member_seed(1, 2)}) failed "
                      "twice: FloatingPointError: non-finite state")
    assert err[1].startswith("taichi-chaff: error: 1 of 4 members failed twice; the other 3 are in ")
    assert members_done(tmp_path / "s") == ["00000.csv", "00001.csv", "00003.csv"]
    assert list(xr.load_dataset(tmp_path / "s" / "sweep.nc")["member"].values) == [0, 1, 3]


def test_ctrl_c_is_one_line_and_the_sweep_resumes(tmp_path, monkeypatch, capsys):
    def interrupted(base, member, out, arch):
        if member.index == 2:
            raise KeyboardInterrupt
        return run_member(base, member, out, arch)

    args = "--vary", VARY[0], "--seeds", "2", "--workers", "0"
    monkeypatch.setattr("taichi_chaff.ensembles.sweep.run_member", interrupted)
    assert cli_sweep(capsys, tmp_path / "s", *args) == (130, ["taichi-chaff: interrupted"])
    assert members_done(tmp_path / "s") == ["00000.csv", "00001.csv"]
    monkeypatch.undo()
    assert cli_sweep(capsys, tmp_path / "s", *args) == (
        0, ["sweep: resuming, 2 of 4 members already done"])
    assert len(members_done(tmp_path / "s")) == 4
    sweep(TINY, VARY, seeds=2, out=tmp_path / "s", workers=0, progress=False, quiet=True)
    assert capsys.readouterr().err == ""


def test_ctrl_c_on_a_local_cluster_is_one_line(tmp_path):
    """SIGINT to the process group, as a terminal's Ctrl-C, while the workers run members."""
    sets = [a for o in TINY_SET for a in ("--set", o)]
    proc = subprocess.Popen([sys.executable, "-m", "taichi_chaff.cli", "sweep", *sets, "--vary",
                             "aero.damping_scale=1:4:50", "--seeds", "4", "--workers", "2",
                             "-o", "s", "--no-progress"],
                            cwd=tmp_path, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            # Ctrl-C as in a terminal, even where this suite runs with SIGINT
                            # ignored (a background job of a shell), which a child inherits
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        # The signal once the first member is done: the workers are running members, and
        # most of the 200 are still to come (a fixed wait let a fast machine finish them all)
        while proc.poll() is None and not members_done(tmp_path / "s"):
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130 and err == "taichi-chaff: interrupted\n", err


def test_a_range_of_an_integer_key_varies_it(capsys, tmp_path):
    """`--vary chaff.count=10:20:3` runs counts 10, 15 and 20 (each member's cloud has that
    many foils: its grounded fraction is a multiple of 1/count); a range with a step that
    is not whole is one line naming the first value that is not an integer."""
    rc, err = cli_sweep(capsys, tmp_path / "s", "--vary", "chaff.count=10:20:3", "--workers", "0")
    assert rc == 0, err
    ds = xr.load_dataset(tmp_path / "s" / "sweep.nc")
    assert list(ds["chaff.count"].values) == [10, 15, 20]
    assert parse_vary("interference.table_size=64:256:4") == ("interference.table_size", [64, 128, 192, 256])
    assert parse_vary("aero.damping_scale=1:4:4")[1] == [1.0, 2.0, 3.0, 4.0]  # a float key stays float
    rc, err = cli_sweep(capsys, tmp_path / "t", "--vary", "chaff.count=10:20:4", "--workers", "0")
    assert rc == 2 and len(err) == 1 and "13.3333 is not an integer" in err[0], err
    assert not (tmp_path / "t").exists()
