"""Output locations: every command that writes checks where it writes before any work.

A new or empty directory is accepted; an existing file, a path under a file, a folder
that cannot be written or a non-empty directory is one line on stderr, exit code 2,
nothing created and no work done. Default run directories are claimed atomically."""

from __future__ import annotations

from pathlib import Path

import pytest
from outputs_common import (
    COMMANDS,
    FILE_OUTPUT,
    NO_EMPTY_CHECK,
    argv_for,
    forbid,
    main,
)


@pytest.mark.parametrize("name", sorted(set(COMMANDS) - NO_EMPTY_CHECK))
@pytest.mark.parametrize("good", ["new", "empty"])
def test_new_or_empty_location_is_accepted(place, monkeypatch, capsys, name, good):
    paths, _ = place
    out = paths[good] + (".md" if name in FILE_OUTPUT else "")
    calls = forbid(monkeypatch, COMMANDS[name][1])
    main(capsys, argv_for(name, out))
    assert calls


def test_validate_replaces_an_existing_file(place, monkeypatch, capsys):
    calls = forbid(monkeypatch, COMMANDS["validate"][1])
    main(capsys, argv_for("validate", "afile"))
    assert calls


def test_an_empty_directory_is_a_run_directory(place, capsys):
    rc, lines = main(capsys, argv_for("run", "empty"))
    assert rc == 0, lines
    assert {"config.yaml", "extents.csv", "provenance.json"} <= {p.name for p in Path("empty").iterdir()}
