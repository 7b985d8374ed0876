"""Figures of a run: cloud views (cf. Figs. 20-23), extents and radiant intensity against
time. A run draws them in its figure worker (``driver.figure_worker``), ``RunResult``'s
``plot_*`` methods in the caller's process."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from taichi_chaff.driver.extents import read_columns
from taichi_chaff.plots.backend import pyplot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

VIEW_TIMES = (0.05, 0.5, 1.0, 2.0)  # the paper's Figs. 20-23
# (panel name, horizontal axis, vertical axis): indices into (x, y, z)
VIEWS = (("side view (x-y)", 0, 1), ("top view (x-z)", 0, 2), ("front view (z-y)", 2, 1))
AXES = "xyz"
FIG_WIDTH = 14.0  # inches


def view_path(plots_dir: Path, t: float) -> Path:
    """The cloud views at the snapshot time t."""
    return Path(plots_dir) / f"cloud_t{t:.2f}s.png"


def view_limits(pos: np.ndarray, i: int, j: int, ground: float | None):
    """(x limits, y limits) of a view of the cloud on axes i, j: the data with a margin,
    from the ground up where the vertical axis is the height y and the ground is on."""
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    pad = 0.05 * float(np.max(hi - lo)) + 0.5
    bottom = ground if j == 1 and ground is not None else lo[j] - pad
    return (lo[i] - pad, hi[i] + pad), (bottom, hi[j] + pad)


def cloud_figure(pos: np.ndarray, grounded: np.ndarray, t: float, ground: float | None) -> Figure:
    """Side, top and front views at equal scale, the grounded foils in their own colour."""
    plt = pyplot()
    on_ground = grounded != 0
    limits = [view_limits(pos, i, j, ground) for _, i, j in VIEWS]
    widths = [np.ptp(xlim) / np.ptp(ylim) for xlim, ylim in limits]  # panels of equal height
    height = min((FIG_WIDTH - 3 * 0.9) / sum(widths), 5.0) + 1.4  # + labels and titles (in)
    fig, axes = plt.subplots(1, 3, figsize=(FIG_WIDTH, height), constrained_layout=True,
                             gridspec_kw=dict(width_ratios=widths))
    for ax, (name, i, j), (xlim, ylim) in zip(axes, VIEWS, limits):
        ax.scatter(pos[~on_ground, i], pos[~on_ground, j], s=4, c="tab:red", alpha=0.7,
                   linewidths=0, label=f"airborne ({np.count_nonzero(~on_ground)})")
        ax.scatter(pos[on_ground, i], pos[on_ground, j], s=9, c="tab:blue", linewidths=0,
                   zorder=3, clip_on=False, label=f"grounded ({np.count_nonzero(on_ground)})")
        if j == 1 and ground is not None:
            ax.axhline(ground, color="saddlebrown", lw=2, zorder=2, label="ground")
        ax.set(xlim=xlim, ylim=ylim, title=name, xlabel=f"{AXES[i]}_g / m", ylabel=f"{AXES[j]}_g / m")
        ax.set_aspect("equal", adjustable="box")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8)
    fig.suptitle(f"chaff cloud at t = {t:.2f} s ({len(pos)} chaffs, {np.count_nonzero(on_ground)} grounded)")
    return fig


def cloud_views(pos: np.ndarray, grounded: np.ndarray, t: float, ground: float | None,
                path: Path) -> None:
    _save(cloud_figure(pos, grounded, t, ground), path)


def _save(fig: Figure, path: Path) -> None:
    fig.savefig(path, dpi=110)
    pyplot().close(fig)


def extents_figure(ext) -> Figure:
    """The X, Y and Z extents (max - min and 1-99 %) against time; ``ext``: columns of
    extents.csv by name."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    for name, color in (("x", "tab:blue"), ("y", "tab:green"), ("z", "tab:orange")):
        ax.plot(ext["t"], ext[f"{name}_len"], color=color, label=f"{name.upper()} (max-min)")
        ax.plot(ext["t"], ext[f"{name}_span_1_99"], color=color, ls="--", label=f"{name.upper()} (1-99%)")
    ax.set_xlabel("t / s")
    ax.set_ylabel("cloud extent / m")
    ax.grid(alpha=0.3)
    ax.legend(ncols=2, fontsize=8)
    return fig


def extents_plot(ext, path: Path) -> None:
    _save(extents_figure(ext), path)


def intensity_figure(columns: dict[str, dict]) -> Figure:
    """Radiant intensity and foils detected against time, one line per camera
    (``columns[camera]``: the columns of intensity_<camera>.csv by name; docs/rendering.md,
    "Radiant intensity")."""
    plt = pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5.6), sharex=True, constrained_layout=True)
    for name, cam in columns.items():
        top.plot(cam["t"], cam["intensity_w_sr"], label=name)
        bottom.plot(cam["t"], cam["detected"], label=name)
    top.set_ylabel("excess radiant intensity / W sr$^{-1}$")
    bottom.set(xlabel="t / s", ylabel="foils detected")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    top.legend(fontsize=8)
    return fig


def intensity_plot(columns: dict[str, dict], path: Path) -> None:
    _save(intensity_figure(columns), path)


def run_extents_plot(run_dir: str | Path) -> Path:
    """plots/extents.png of a run directory, from its extents.csv."""
    run_dir = Path(run_dir)
    ext = read_columns(run_dir / "extents.csv")
    path = run_dir / "plots" / "extents.png"
    extents_plot(ext, path)
    return path
