"""The progress display of the long operations (sweep, calibrate, validate), on stderr."""

from __future__ import annotations

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from taichi_chaff.heartbeat import Heartbeat, wanted


class Display:
    """``label``, a bar over ``total`` items, the elapsed time and a status line saying
    what runs now; without a terminal, the same as a plain line every 10 s
    (``taichi_chaff.heartbeat``); nothing at all when ``quiet``."""

    def __init__(self, label: str, total: int, quiet: bool = False):
        self.label, self.total, self.done, self.text = label, total, 0, ""
        self.plain = Heartbeat(label) if wanted(quiet) else None
        self.bar = Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                            TextColumn("{task.description}"), console=Console(stderr=True),
                            disable=quiet or self.plain is not None)
        self.task = self.bar.add_task("", total=total)
        self._line()

    def __enter__(self) -> Display:
        self.bar.start()
        return self

    def __exit__(self, *exc) -> None:
        self.bar.stop()
        if self.plain is not None:
            self.plain.close()

    def _line(self) -> None:
        if self.plain is not None:
            self.plain.status(f"{self.done}/{self.total} done" + (f", {self.text}" if self.text else ""))

    def status(self, text: str) -> None:
        self.text = text
        self.bar.update(self.task, description=text)
        self._line()

    def advance(self) -> None:
        self.done += 1
        self.bar.advance(self.task)
        self._line()
