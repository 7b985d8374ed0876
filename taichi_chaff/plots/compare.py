"""The extents of ``taichi-chaff compare``: the footage's against the run's (``extents.png``,
docs/compare.md)."""

from __future__ import annotations

from pathlib import Path

from taichi_chaff.plots.backend import pyplot


def plot_extents(rows: list[dict], path: Path, with_sim: bool) -> None:
    """Envelope and 1-99 % span against time from the rows of compare.csv: footage solid,
    with ``with_sim`` the run's rendering dashed and the run's foils from their positions
    dotted."""
    plt = pyplot()
    t = [r["t"] for r in rows]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, measure_, title in zip(axes, ("len", "span_1_99"), ("envelope (max - min)", "1-99 % span")):
        for name, colour in (("x", "C0"), ("y", "C1")):
            key = f"{name}_{measure_}"
            ax.plot(t, [r[key] for r in rows], color=colour, label=f"{name.upper()} footage")
            if with_sim:
                ax.plot(t, [r[f"sim_{key}"] for r in rows], color=colour, ls="--", marker=".",
                        label=f"{name.upper()} run, rendered")
                ax.plot(t, [r[f"pos_{key}"] for r in rows], color=colour, ls=":",
                        label=f"{name.upper()} run, positions")
        ax.set(xlabel="time since launch (s)", title=title)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("extent (m)")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
