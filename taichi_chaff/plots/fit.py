"""The fit of ``taichi-chaff calibrate``: measured and fitted extents against time
(``fit.png``, docs/calibration.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from taichi_chaff.plots.backend import pyplot


def plot_fit(t: np.ndarray, measured: dict[str, np.ndarray], fitted: dict[str, np.ndarray],
             path: Path) -> None:
    """Each measured extent (points) and the fitted scenario's (line) at the times t."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    for c, color in zip(measured, ("tab:blue", "tab:green", "tab:orange")):
        ax.plot(t, measured[c], "o", color=color, label=f"{c} measured")
        ax.plot(t, fitted[c], "-", color=color, label=f"{c} fitted")
    ax.set_xlabel("t / s")
    ax.set_ylabel("extent / m")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
