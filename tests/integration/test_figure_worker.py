"""The figure worker beside a run (driver/figure_worker.py): figures drawn there, failures raised."""

from __future__ import annotations

import numpy as np
import pytest

from taichi_chaff.driver.figure_worker import FigureWorker


def test_the_worker_draws_the_figures_in_order(tmp_path):
    rng = np.random.default_rng(0)
    pos, grounded = rng.uniform(0.0, 5.0, (20, 3)), np.zeros(20, np.int8)
    w = FigureWorker()
    for k in range(2):
        w.submit("cloud_views", pos, grounded, 0.5 * k, None, tmp_path / f"c{k}.png")
    w.close()
    assert [p.name for p in sorted(tmp_path.glob("*.png"))] == ["c0.png", "c1.png"]


def test_a_failing_figure_fails_at_close():
    w = FigureWorker()
    w.submit("no_such_figure")
    with pytest.raises(RuntimeError, match="no_such_figure"):
        w.close()
