"""What the outputs tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

from __future__ import annotations

import pytest

from taichi_chaff.errors import UserError

from helpers import run_cli

TINY = [a for o in ("chaff.count=20", "cameras=[]", "time.duration_s=0.01",
                    "time.output_interval_s=0.01", "interference.enabled=false")
        for a in ("--set", o)]


NOT_WRITABLE = "/proc/taichi-chaff-out"  # not writable even for root


class Reached(UserError):
    """Raised by a command's work function in place of the work."""


# command: (arguments, "OUT" standing for the output location; its work functions)
COMMANDS = {
    "run": (["run", *TINY, "--no-progress", "-o", "OUT"], ["taichi_chaff.driver.runner.run"]),
    "sweep": (["sweep", "--vary", "chaff.count=20,30", "--workers", "0", "--no-progress", "-o", "OUT"],
              ["taichi_chaff.ensembles.sweep.run_member"]),
    "validate": (["validate", "-o", "OUT"],
                 ["taichi_chaff.validation.report.table1_section",
                  "taichi_chaff.validation.report.cloud_extents"]),
    "calibrate": (["calibrate", "--measured", "measured.csv", "--fit", "chaff.density_kg_m3=2000:9000",
                   "-o", "OUT"], ["taichi_chaff.ensembles.calibrate.calibrate"]),
    "compare": (["compare", "footage.npy", "--camera", "camera.yaml", "-o", "OUT"],
                ["taichi_chaff.footage.compare.compare"]),
    "render": (["render", "OUT"], ["taichi_chaff.driver.rerender.render_run"]),
}


FILE_OUTPUT = {"validate"}  # writes a file: an existing file is replaced, a directory refused


NO_EMPTY_CHECK = {"render"}  # writes frames/ into an existing run directory


@pytest.fixture
def place(tmp_path, monkeypatch):
    """cwd = tmp_path, holding a file, an empty and a non-empty folder and calibrate's
    measured CSV; gives the path of each location and a function listing the tree."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    (tmp_path / "empty").mkdir()
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("x")
    (tmp_path / "measured.csv").write_text("t,x_len,y_len\n0.1,1,1\n0.2,2,2\n")
    paths = {"existing-file": "afile", "under-a-file": "afile/sub", "not-writable": NOT_WRITABLE,
             "non-empty-dir": "full", "new": "new/out", "empty": "empty"}
    return paths, lambda: sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))


def forbid(monkeypatch, targets: list[str]) -> list[int]:
    """Replace the work functions by ones that record the call and raise ``Reached``."""
    calls = []

    def reached(*args, **kwargs):
        calls.append(1)
        raise Reached("work reached")

    for target in targets:
        monkeypatch.setattr(target, reached)
    return calls


def main(capsys, argv):
    rc, _, err = run_cli(capsys, argv)
    return rc, err.splitlines()


def argv_for(name: str, out: str) -> list[str]:
    return [out if a == "OUT" else a for a in COMMANDS[name][0]]
