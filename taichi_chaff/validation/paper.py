"""The paper's published numbers, read from the shipped data files."""

from __future__ import annotations

from importlib import resources

import numpy as np


def read(name: str) -> np.ndarray:
    """A CSV of data/paper/ as a structured array; ``#`` lines are comments (skipped
    before the header, so that a comment cannot become the column names)."""
    path = resources.files("taichi_chaff.data") / "paper" / name
    with path.open(encoding="utf-8") as fh:
        lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    return np.atleast_1d(np.genfromtxt(lines, delimiter=",", names=True))
