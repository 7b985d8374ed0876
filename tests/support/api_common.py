"""What the api tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import taichi_chaff

DOC = Path(__file__).resolve().parents[2] / "docs" / "api.md"


BLOCKS = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)


CAMERA = ("[{name: cam, position_m: [-1, 1.5, 30], look_at_m: [0, 1.6, 0], resolution: [32, 24], "
          "focal_length_m: 0.002}]")


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """The default scenario, small and short, with one small camera, kept in memory too."""
    out = tmp_path_factory.mktemp("api") / "run"
    res = taichi_chaff.run(None, out_dir=out, keep_snapshots=True,
                           overrides=["chaff.count=30", "time.duration_s=0.1", f"cameras={CAMERA}"])
    return res, out
