"""Host-side tests of the subject of tests/integration/test_errors.py."""

import importlib
import sys

import numpy as np
import pytest
from errors_common import assert_one_line

from taichi_chaff import cli
from taichi_chaff.driver import resources
from taichi_chaff.errors import ConfigError, UserError
from taichi_chaff.physics.aero import AeroTableError
from taichi_chaff.runtime import ArchError
from taichi_chaff.scenario.load import load_scenario

from helpers import run_cli


@pytest.mark.parametrize("error", [UserError("footage.avi: bad frames"),
                                   ConfigError("chaff.count: too many"),
                                   AeroTableError("aero table x.csv: no data rows"),
                                   ArchError("--arch cuda: not available here")])
def test_user_error_is_one_line_exit_2(capsys, monkeypatch, error):
    def fail(args):
        raise error

    monkeypatch.setattr(cli, "_cmd_run", fail)
    assert_one_line(*run_cli(capsys, ["run"]), str(error))


def test_output_path_that_is_a_file_is_one_line(capsys, tmp_path):
    (tmp_path / "out").write_text("x")
    assert_one_line(*run_cli(capsys, ["run", "-o", str(tmp_path / "out"), "--no-progress"]), "-o")


def test_render_of_a_non_run_directory_is_one_line(capsys, tmp_path):
    assert_one_line(*run_cli(capsys, ["render", str(tmp_path)]), "not a run directory")


@pytest.mark.parametrize("error", [ZeroDivisionError("float division by zero"),
                                   np.linalg.LinAlgError("Singular matrix"),  # a ValueError
                                   KeyError("pos")])
def test_internal_error_shows_traceback_and_asks_for_a_report(capsys, monkeypatch, tmp_path,
                                                              error):
    def fail(*args, **kwargs):
        raise error

    # Deep in the command: what `run` calls first, not the command function itself.
    monkeypatch.setattr("taichi_chaff.scenario.load.load_scenario", fail)
    rc, out, err = run_cli(capsys, ["run", "-o", str(tmp_path / "out"), "--no-progress"])
    assert rc == 1
    assert "Traceback (most recent call last)" in err and type(error).__name__ in err
    last = err.splitlines()[-1]
    assert last.startswith("taichi-chaff: internal error; please report it")
    assert "traceback above" in last
    assert not (tmp_path / "out").exists()


def test_non_finite_state_stays_one_line_exit_1(capsys, monkeypatch):
    def fail(args):
        raise FloatingPointError("non-finite chaff state at t = 0.0100 s (reduce time.dt_s)")

    monkeypatch.setattr(cli, "_cmd_run", fail)
    rc, out, err = run_cli(capsys, ["run"])
    assert rc == 1 and "Traceback" not in err
    assert err.splitlines() == ["taichi-chaff: error: non-finite chaff state at t = 0.0100 s "
                                "(reduce time.dt_s)"]


def test_interrupt_is_exit_130(capsys, monkeypatch):
    def stop(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_cmd_run", stop)
    rc, _, err = run_cli(capsys, ["run"])
    assert rc == 130 and "Traceback" not in err


@pytest.mark.parametrize("cls", [ConfigError, AeroTableError, ArchError])
def test_error_classes_are_user_errors(cls):
    assert issubclass(cls, UserError)


def test_error_classes_keep_their_builtin_bases():
    """Callers that caught the built-in class still catch them."""
    assert issubclass(ConfigError, ValueError) and issubclass(AeroTableError, ValueError)
    assert issubclass(ArchError, RuntimeError)


@pytest.mark.parametrize("function, args, kwargs, message", [
    ("ensembles.sweep.sweep", [None, []], {"seeds": 0}, "seeds = 0: must be an integer >= 1"),
    ("ensembles.sweep.sweep", [None, []], {"workers": -2}, "workers = -2: must be an integer >= 0"),
    ("ensembles.predict.predict", [None], {"members": 1}, "members = 1: must be an integer >= 2"),
    ("ensembles.predict.predict", [None], {"connect_timeout": float("nan")},
     "connect_timeout = nan: must be a finite number > 0"),
    ("ensembles.calibrate.calibrate", [None, "m.csv", ["aero.cx0=0:1"]], {"starts": 0},
     "starts = 0: must be an integer >= 1"),
    ("validation.report.validate", [], {"count": 2.5}, "count = 2.5: must be an integer >= 1"),
])
def test_library_refuses_bad_counts_by_argument_name(tmp_path, function, args, kwargs, message):
    """A library function called with a bad count raises a ``UserError`` naming its
    argument and value (not a command-line flag), before anything is written."""
    module, name = f"taichi_chaff.{function}".rsplit(".", 1)
    call = getattr(importlib.import_module(module), name)
    out = {"ensembles.calibrate.calibrate": {}}.get(function, {"out": tmp_path / "out"})
    with pytest.raises(UserError) as exc:
        call(*args, **kwargs, **out)
    assert str(exc.value) == message
    assert list(tmp_path.iterdir()) == []


def test_render_run_refusals_are_config_errors(tmp_path):
    from taichi_chaff.driver.rerender import render_run

    with pytest.raises(ConfigError, match="not a run directory"):
        render_run(tmp_path)


def test_huge_cloud_is_refused_naming_chaff_count(monkeypatch):
    sc = load_scenario(None, ["chaff.count=50000000", "cameras=[]"])
    monkeypatch.setattr(resources, "available_memory", lambda: 2**30)
    with pytest.raises(ConfigError, match=r"^chaff\.count: 50000000 chaffs need about [\d.]+ GiB "
                                          r"of memory, 1\.0 GiB available$"):
        resources.check_resources(sc, None, False, 1)


def test_unknown_free_memory_skips_the_memory_check_only(monkeypatch, tmp_path):
    """A cloud that no memory holds passes when the free memory is unknown; the disk is
    still checked."""
    sc = load_scenario(None, ["chaff.count=50000000", "cameras=[]"])
    monkeypatch.setattr(resources, "available_memory", lambda: None)
    resources.check_resources(sc, None, True, 10)
    monkeypatch.setattr(resources, "_free_disk", lambda path: 10**6)
    with pytest.raises(ConfigError, match=r"^output\.snapshots: "):
        resources.check_resources(sc, tmp_path / "out", True, 10)


def test_snapshots_larger_than_the_disk_are_refused(monkeypatch, tmp_path):
    sc = load_scenario(None, ["chaff.count=1000", "cameras=[]"])
    monkeypatch.setattr(resources, "available_memory", lambda: 2**40)
    monkeypatch.setattr(resources, "_free_disk", lambda path: 10**6)
    with pytest.raises(ConfigError, match=r"^output\.snapshots: "):
        resources.check_resources(sc, tmp_path / "out", False, 100)
    resources.check_resources(sc, tmp_path / "out", False, 1)  # 145 kB: fits


def test_memory_grows_with_precision_count_and_snapshots():
    f64 = load_scenario(None, ["chaff.count=1000", "cameras=[]"])
    f32 = load_scenario(None, ["chaff.count=1000", "cameras=[]", "numerics.precision=f32"])
    assert resources.run_memory_bytes(f32, False, 1) < resources.run_memory_bytes(f64, False, 1)
    kept = resources.run_memory_bytes(f64, True, 5) - resources.run_memory_bytes(f64, False, 5)
    assert kept == 5 * 1000 * (13 * 8 + 4)
    isolated = load_scenario(None, ["chaff.count=1000", "interference.enabled=false"])
    assert resources.grid_bytes(isolated) == 0 < resources.grid_bytes(f64)


MEMINFO = """MemTotal:       16318412 kB
MemFree:         1203740 kB
MemAvailable:    9876543 kB
Buffers:          402112 kB
"""


def test_meminfo_fallback(monkeypatch, tmp_path):
    assert resources.meminfo_available(MEMINFO) == 9876543 * 1024
    assert resources.meminfo_available("MemTotal: 1 kB\n") is None
    monkeypatch.setitem(sys.modules, "psutil", None)  # as if not installed
    (tmp_path / "meminfo").write_text(MEMINFO)
    monkeypatch.setattr(resources, "MEMINFO", tmp_path / "meminfo")
    assert resources.available_memory() == 9876543 * 1024
    monkeypatch.setattr(resources, "MEMINFO", tmp_path / "absent")
    assert resources.available_memory() is None  # and so no memory check


def _big(path, line: str, size: int):
    path.write_text(line * (size // len(line) + 1))
    return path


@pytest.mark.parametrize("make, args, must_name", [
    (lambda d: _big(d / "big.yaml", "# a comment line of a large scenario\n", 11 * 2**20),
     lambda d: ["run", str(d / "big.yaml")], "more than the 10 MB"),
    (lambda d: _big(d / "cam.yaml", "# comment\n", 11 * 2**20),
     lambda d: ["compare", str(d / "f.npy"), "--camera", str(d / "cam.yaml"), "-o", str(d / "o")],
     "--camera"),
    (lambda d: _big(d / "m.csv", "0.1,1,1\n", 11 * 2**20),
     lambda d: ["calibrate", "--measured", str(d / "m.csv"), "--fit", "aero.cx0=0:0.1",
                "-o", str(d / "o")], "--measured"),
])
def test_inputs_above_10_mb_are_refused_at_once(capsys, tmp_path, make, args, must_name):
    import time

    make(tmp_path)
    np.save(tmp_path / "f.npy", np.zeros((3, 4, 4), np.uint16))
    t0 = time.perf_counter()
    rc, out, err = run_cli(capsys, args(tmp_path))
    assert time.perf_counter() - t0 < 2.0
    assert_one_line(rc, out, err, must_name)
    assert "MB" in err and not (tmp_path / "o").exists()


@pytest.mark.parametrize("text, where", [
    ("chaff:\n  count: 10\n\tseed: 3\n", "line 3, column 1"),
    ("chaff: {count: 10\n", "line 2, column 1"),
])
def test_yaml_errors_give_line_and_column(capsys, tmp_path, text, where):
    (tmp_path / "s.yaml").write_text(text)
    assert_one_line(*run_cli(capsys, ["run", str(tmp_path / "s.yaml")]), where)


def test_first_output_file_is_made_exclusively(tmp_path):
    """open_first: the first file of a new directory (made too) is this process's; one that
    another made first is the one-line `taken` error, the file left as it was."""
    from taichi_chaff.outdir import open_first

    with open_first(tmp_path / "new" / "first.csv", encoding="utf-8") as fh:
        fh.write("mine")
    with pytest.raises(ConfigError, match=r"^-o .*new: holds the files of another run or process"):
        open_first(tmp_path / "new" / "first.csv", encoding="utf-8")
    assert (tmp_path / "new" / "first.csv").read_text() == "mine"
