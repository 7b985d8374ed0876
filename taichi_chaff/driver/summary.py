"""Rich summary table of a run's extents."""

from __future__ import annotations

import numpy as np
from rich.console import Console
from rich.table import Table

TABLE_TIMES = (0.05, 0.2, 0.5, 0.8, 1.0, 1.5, 2.0)  # sec. 5.1 and Table 4


def print_summary(res, console: Console | None = None) -> None:
    console = console or Console()
    t = res.times
    shown = {int(np.argmin(np.abs(t - x))) for x in TABLE_TIMES if x <= t[-1] + 1e-9}
    shown = sorted(shown | {len(t) - 1})  # the paper's times and the last one
    tab = Table(title=f"{res.scenario.name}: cloud extents (max-min, m)")
    for col in ("t / s", "X", "Y", "Z", "X 1-99%", "Y 1-99%", "Z 1-99%", "grounded"):
        tab.add_column(col, justify="right")
    e = res.extents
    for k in shown:
        tab.add_row(f"{t[k]:.2f}", *(f"{e[c][k]:.2f}" for c in ("x_len", "y_len", "z_len",
                                                                "x_span_1_99", "y_span_1_99", "z_span_1_99")),
                    f"{100 * e['grounded_frac'][k]:.0f}%")
    console.print(tab)
    if res.run_dir is not None:
        console.print(f"run directory: {res.run_dir}")
