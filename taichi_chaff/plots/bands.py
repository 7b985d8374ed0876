"""The prediction bands of ``taichi-chaff predict`` against time (``bands.png``,
docs/prediction.md)."""

from __future__ import annotations

from pathlib import Path

from taichi_chaff.plots.backend import pyplot


def plot_bands(pred, rows: list[list[str]], path: Path, title: str) -> None:
    """One row of panels per list of columns in ``rows``, one panel per column of
    ``pred`` (an ``ensembles.predict.Prediction``) against time: 5-95 % and 25-75 % bands,
    the median, the measured points; an image-based envelope (``img_<camera>_len``) with
    the median of the detected foils' envelope from their positions dashed."""
    plt = pyplot()
    ncol = max(len(r) for r in rows)
    fig, axes = plt.subplots(len(rows), ncol, figsize=(3.6 * ncol, 3.4 * len(rows)), squeeze=False)
    for ax_row, cols in zip(axes, rows):
        for ax in ax_row[len(cols):]:
            ax.set_visible(False)
        for ax, c in zip(ax_row, cols):
            b = pred.bands[c]
            ax.fill_between(pred.t, b[0], b[4], color="C0", alpha=0.2, lw=0, label="5-95 %")
            ax.fill_between(pred.t, b[1], b[3], color="C0", alpha=0.4, lw=0, label="25-75 %")
            ax.plot(pred.t, b[2], color="C0", label="median")
            if c.startswith("img_"):
                ax.plot(pred.t, pred.median("pos_" + c[4:]), "k--", lw=1, label="positions, median")
            if pred.comparison is not None:
                pts = [(r["t"], r["measured"]) for r in pred.comparison.rows if r["extent"] == c]
                if pts:
                    ax.plot(*zip(*pts), "k.", label="measured")
            ax.set_xlabel("t (s)")
            ax.set_ylabel("W/sr" if c.startswith("intensity_") else "m")
            ax.set_title(c)
        ax_row[0].legend(fontsize=8)
    fig.suptitle(f"{title}: prediction band, {len(pred.seeds)} members")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
