"""Figures drawn beside the run: a worker process that draws ``plots.run`` figures while
the simulation steps (docs/performance.md, "Outputs off the critical path").

``FigureWorker.submit(name, *args)`` hands one call of ``taichi_chaff.plots.run.<name>``
to a worker process (``python -m taichi_chaff.driver.figure_worker``, in its own session,
so that Ctrl-C reaches only the run, which then closes it). The worker draws the calls in
order, one figure each; ``close`` waits for all of them and raises if one failed, so that
a failed figure is a failure of the run.
"""

from __future__ import annotations

import pickle
import sys
import traceback

from taichi_chaff.pipes import PipedWorker


class FigureWorker:
    def __init__(self):
        self._worker = PipedWorker("taichi_chaff.driver.figure_worker", "plots")  # a few small calls

    def submit(self, name: str, *args) -> None:
        self._worker.put(pickle.dumps((name, args), protocol=pickle.HIGHEST_PROTOCOL))

    def close(self) -> None:
        self._worker.close()


def serve(stream) -> None:
    """Worker: draw pickled (name, args) calls until end of input; the first failure ends it."""
    from taichi_chaff.plots import run

    while True:
        try:
            name, args = pickle.load(stream)
        except EOFError:
            return
        getattr(run, name)(*args)


if __name__ == "__main__":
    try:
        serve(sys.stdin.buffer)
    except Exception:  # noqa: BLE001 - reported to the run through the exit status and stderr
        traceback.print_exc()
        sys.exit(1)
