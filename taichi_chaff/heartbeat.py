"""Plain progress lines for a log: what runs, and how long it has run, every EVERY_S seconds.

Without a terminal (a log file, a pipe, a batch job) the long commands write these lines
to stderr instead of their progress bars. They come from a process of their own, fed the
current status through a pipe: a kernel launch holds Python's lock for its whole length,
its compilation included, so a thread of the run could not write meanwhile.
``python -m taichi_chaff.heartbeat EVERY LABEL`` is that process.
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import time

EVERY_S = float(os.environ.get("TAICHI_CHAFF_HEARTBEAT_S", 10.0))  # seconds between the lines
# "1": the notes on stderr of a command (the compile notice, runtime.FirstLaunch) are on; set
# by the command line unless -q, and inherited by the processes it starts (Dask workers)
NOTES_ENV = "TAICHI_CHAFF_NOTES"


def notes_on() -> bool:
    return os.environ.get(NOTES_ENV) == "1"


def wanted(quiet: bool = False) -> bool:
    """Whether the plain lines replace the progress bars: stderr is no terminal, not quiet."""
    return not quiet and not sys.stderr.isatty()


def elapsed(seconds: float) -> str:
    m, s = divmod(int(seconds), 60)
    return f"{m // 60}:{m % 60:02d}:{s:02d}"


class Heartbeat:
    """While open, ``LABEL: STATUS (H:MM:SS elapsed)`` on stderr every ``every`` seconds,
    STATUS the last text given to ``status``. A context manager; ``close`` ends it."""

    def __init__(self, label: str, every: float | None = None):
        every = EVERY_S if every is None else every
        self._proc = subprocess.Popen([sys.executable, "-m", "taichi_chaff.heartbeat", str(every), label],
                                      stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                      start_new_session=True)  # Ctrl-C reaches the run, which closes it

    def status(self, text: str) -> None:
        try:
            self._proc.stdin.write(text.replace("\n", " ").encode() + b"\n")
            self._proc.stdin.flush()
        except OSError:  # the process has gone: the run goes on without its lines
            pass

    def close(self) -> None:
        try:
            self._proc.stdin.close()
        except OSError:
            pass
        self._proc.wait()

    def __enter__(self) -> Heartbeat:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def main(every: float, label: str) -> None:
    """Write the line on each tick until stdin closes; each line read is the new status."""
    t0 = time.monotonic()
    due, status, pending = t0 + every, "working", b""
    fd = sys.stdin.fileno()
    while True:
        ready, _, _ = select.select([fd], [], [], max(0.0, due - time.monotonic()))
        if ready:
            data = os.read(fd, 65536)
            if not data:
                return
            *lines, pending = (pending + data).split(b"\n")
            if lines:
                status = lines[-1].decode(errors="replace")
            continue
        now = time.monotonic()
        print(f"{label}: {status} ({elapsed(now - t0)} elapsed)", file=sys.stderr, flush=True)
        due = now + every


if __name__ == "__main__":
    main(float(sys.argv[1]), sys.argv[2])
