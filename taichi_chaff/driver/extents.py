"""Cloud extents at one output time: the columns of extents.csv."""

from __future__ import annotations

import numpy as np

COLUMNS = ("t", "x_len", "y_len", "z_len", "x_span_1_99", "y_span_1_99", "z_span_1_99",
           "cx", "cy", "cz", "grounded_frac")
# A span column's former name ends in FORMER_SPAN (x_p98, pos_x_p98, img_<camera>_x_p98):
# the readers take such files for one more release, the column under its name of today.
FORMER_SPAN, SPAN = "_p98", "_span_1_99"


def current_name(column: str) -> str:
    """``column``, or the name of today of a former span column (``x_p98``: ``x_span_1_99``)."""
    return column.removesuffix(FORMER_SPAN) + SPAN if column.endswith(FORMER_SPAN) else column


def read_columns(path) -> dict[str, np.ndarray]:
    """The columns of a CSV that taichi-chaff wrote (extents.csv, compare.csv, a member's
    table), by name; a former span name is read as today's (``current_name``)."""
    data = np.atleast_1d(np.genfromtxt(path, delimiter=",", names=True))
    return {current_name(c): np.asarray(data[c]) for c in data.dtype.names}


def extents_row(t: float, pos: np.ndarray, grounded: np.ndarray) -> dict[str, float]:
    """Full (max - min) spans, 1st-99th percentile spans, centroid, grounded fraction."""
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    p1, p99 = np.percentile(pos, [1.0, 99.0], axis=0)
    c = pos.mean(axis=0)
    vals = [t, *(hi - lo), *(p99 - p1), *c, float(np.mean(grounded != 0))]
    return dict(zip(COLUMNS, (float(x) for x in vals)))
