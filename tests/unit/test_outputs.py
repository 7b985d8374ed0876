"""Host-side tests of the subject of tests/integration/test_outputs.py."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest
from outputs_common import (
    COMMANDS,
    FILE_OUTPUT,
    NO_EMPTY_CHECK,
    TINY,
    argv_for,
    forbid,
    main,
)

from taichi_chaff import outdir
from taichi_chaff.errors import ConfigError

IS_ROOT = os.geteuid() == 0


# bad location: the text the error line names
BAD = {
    "existing-file": "not a directory",
    "under-a-file": "afile is not a directory",
    "not-writable": "cannot write in /proc",
    "non-empty-dir": "not empty",
}


def one_line(rc, lines, *texts):
    assert rc == 2, lines
    assert len(lines) == 1 and lines[0].startswith("taichi-chaff: error: "), lines
    assert all(t in lines[0] for t in texts), lines[0]


CASES = [(name, bad) for name in COMMANDS for bad in BAD
         if not (name in FILE_OUTPUT and bad == "existing-file")
         and not (name in NO_EMPTY_CHECK and bad == "non-empty-dir")]


@pytest.mark.parametrize("name, bad", CASES)
def test_bad_output_location_is_one_line_before_any_work(place, monkeypatch, capsys, name, bad):
    paths, tree = place
    bad_text = "is a directory" if name in FILE_OUTPUT and bad == "non-empty-dir" else BAD[bad]
    calls = forbid(monkeypatch, COMMANDS[name][1])
    before = tree()
    rc, lines = main(capsys, argv_for(name, paths[bad]))
    one_line(rc, lines, paths[bad], bad_text)
    assert not calls, "work was done before the output location was checked"
    assert tree() == before


@pytest.mark.parametrize("name", list(COMMANDS))
def test_folder_without_write_permission(place, monkeypatch, capsys, name):
    """A folder the process may not write in, as os.access reports it (root may write
    anywhere, so the permission is taken away here rather than by chmod)."""
    paths, tree = place
    real = os.access
    denied = Path("empty").absolute()
    monkeypatch.setattr(os, "access",
                        lambda p, mode, **kw: real(p, mode, **kw) and Path(p).absolute() != denied)
    calls = forbid(monkeypatch, COMMANDS[name][1])
    before = tree()
    rc, lines = main(capsys, argv_for(name, "empty/out"))
    one_line(rc, lines, "empty/out", "permission denied")
    assert not calls and tree() == before


@pytest.mark.skipif(IS_ROOT, reason="root writes in read-only folders")
def test_read_only_folder_by_mode(place, monkeypatch, capsys):
    _, tree = place
    ro = Path("empty")
    ro.chmod(0o555)
    try:
        calls = forbid(monkeypatch, COMMANDS["run"][1])
        rc, lines = main(capsys, argv_for("run", "empty/out"))
    finally:
        ro.chmod(0o755)
    one_line(rc, lines, "cannot write in")
    assert not calls


def test_default_run_directory_in_a_folder_that_cannot_be_written(monkeypatch, capsys):
    monkeypatch.chdir("/proc")
    calls = forbid(monkeypatch, COMMANDS["run"][1])
    rc, lines = main(capsys, ["run", *TINY, "--no-progress"])
    one_line(rc, lines, "default -o runs", "cannot write in /proc")
    assert not calls


def test_sweep_resumes_only_in_its_own_directory(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "manifest.json").write_text("{}")
    (mine / "members").mkdir()
    assert outdir.check_output_dir(mine, resume="manifest.json") == mine
    with pytest.raises(ConfigError, match="holds no manifest.json to resume from"):
        outdir.check_output_dir(tmp_path, resume="manifest.json")


def test_checks_leave_nothing_behind(tmp_path):
    outdir.check_output_dir(tmp_path / "a" / "b")
    outdir.check_output_file(tmp_path / "c" / "report.md")
    assert not any(tmp_path.iterdir())


@pytest.fixture
def frozen(monkeypatch):
    """Every claim in the same second."""
    monkeypatch.setattr(outdir, "_stamp", lambda: "20250101-120000")


def test_claims_in_the_same_second_are_distinct(tmp_path, frozen):
    with outdir.claim_run_dir(tmp_path / "runs") as a, outdir.claim_run_dir(tmp_path / "runs") as b:
        assert a != b and a.is_dir() and b.is_dir()
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["20250101-120000", "20250101-120000-1"]


def test_concurrent_claims_are_distinct(tmp_path, frozen):
    got, barrier = [], threading.Barrier(8)

    def claim():
        barrier.wait()
        with outdir.claim_run_dir(tmp_path / "runs") as path:
            got.append(path)

    threads = [threading.Thread(target=claim) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(set(got)) == 8


@pytest.mark.parametrize("root_exists", [False, True])
def test_a_failed_run_leaves_no_claimed_directory(tmp_path, frozen, root_exists):
    root = tmp_path / "runs"
    if root_exists:
        root.mkdir()
    with pytest.raises(ConfigError), outdir.claim_run_dir(root):
        raise ConfigError("chaff.count: too many")
    assert root.exists() == root_exists and not (root_exists and any(root.iterdir()))
