"""The unit tier: host-side code only, no process started (each test is refused one)."""

from __future__ import annotations

import subprocess

import pytest


@pytest.fixture(autouse=True)
def no_subprocess(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a unit test starts no process: move it to tests/integration")

    monkeypatch.setattr(subprocess.Popen, "__init__", refuse)
