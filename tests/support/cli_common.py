"""What the cli tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import ISOLATED

FAST = [a for o in ISOLATED for a in ("--set", o)]  # no interference: quick to compile


def cli(args, cwd, timeout=300):
    return subprocess.run([sys.executable, "-m", "taichi_chaff.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("ok")
    args = ["run", "--set", "time.duration_s=0.1", "--set", "chaff.count=50", "--seed", "5",
            "--set", "time.output_interval_s=0.05", "-o", "out", "--no-progress", *FAST]
    return cli(args, cwd), cwd / "out"


def read_extents(out):
    with open(out / "extents.csv", newline="") as fh:
        return list(csv.DictReader(fh))


BAD_YAML = "chaff:\n  count: [1, 2\n"


LIST_YAML = "- chaff\n- count\n"


BAD_VALUE_YAML = "chaff:\n  count: -5\n"


def _prepare(cwd: Path) -> None:
    (cwd / "bad.yaml").write_text(BAD_YAML)
    (cwd / "list.yaml").write_text(LIST_YAML)
    (cwd / "bad_value.yaml").write_text(BAD_VALUE_YAML)


def check_error(proc, cwd, must_name):
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-1500:])
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].strip(), proc.stderr
    assert any(s in lines[0] for s in must_name), lines[0]
    assert not (cwd / "runs").exists() and not (cwd / "out").exists()
    leftovers = {p.name for p in cwd.iterdir()} - {"bad.yaml", "list.yaml", "bad_value.yaml"}
    assert not leftovers, leftovers
