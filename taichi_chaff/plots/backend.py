"""matplotlib for every figure of the package, in one place: imported by the first figure
drawn and set to the Agg backend (files, no display), so that importing taichi_chaff, its
command line or a run (which draws its figures in the figure worker) does not import it."""

from __future__ import annotations


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
