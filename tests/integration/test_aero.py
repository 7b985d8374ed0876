"""Coefficient table: default construction against the paper's Table 1, schema
validation, resampling and file round trip."""

import subprocess
import sys
from pathlib import Path

import numpy as np

from taichi_chaff.physics.aero import (
    build_default_table,
    load_table,
    write_table,
)
from taichi_chaff.scenario.schema import Aero


def test_build_script_writes_the_table_of_its_options(tmp_path):
    """scripts/build_aero_table.py writes the table that its options build (as written and
    read back), and refuses an option out of its range with one line naming it."""
    script = [sys.executable, str(Path(__file__).resolve().parents[2] / "scripts" / "build_aero_table.py")]
    proc = subprocess.run([*script, "--cx0", "0.011", "--output", str(tmp_path / "t.csv")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    write_table(build_default_table(aero=Aero(cx0=0.011)), tmp_path / "expected.csv")
    got, want = load_table(tmp_path / "t.csv"), load_table(tmp_path / "expected.csv")
    for name in ("mach", "alpha_deg", "sideslip_deg", "cx", "cy", "xf_c"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
    assert not np.array_equal(got.cx, load_table().cx)  # the option made a difference
    bad = subprocess.run([*script, "--cx0", "-1", "--output", str(tmp_path / "bad.csv")],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and bad.stderr.splitlines()[-1].startswith("build_aero_table.py: error: cx0")
    assert not (tmp_path / "bad.csv").exists()
