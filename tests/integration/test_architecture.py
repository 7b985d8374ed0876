"""The stages import one way (docs/architecture.md), with no cycle and no module reload;
matplotlib is imported by the first figure, in one place."""

from __future__ import annotations

import subprocess
import sys

from architecture_common import _modules


def test_no_module_imports_matplotlib_before_a_figure():
    """The package, its command line, and every other module import matplotlib only when
    a figure is drawn (a run draws its figures in the figure worker)."""
    mods = sorted(m for m in _modules() if not m.endswith("__main__"))
    code = ("import importlib, sys\n"
            "import taichi_chaff\n"
            "print('matplotlib' in sys.modules)\n"
            "import taichi_chaff.cli\n"
            "print('matplotlib' in sys.modules)\n"
            f"for m in {mods!r}:\n"
            "    importlib.import_module(m)\n"
            "print('matplotlib' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False", "False"], out.stdout
