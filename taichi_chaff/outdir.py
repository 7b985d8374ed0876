"""Where a command writes: checked before any computation, and default run directories.

A usable output directory is new or empty, in a place that can be written; anything
else is a one-line ``ConfigError``. The checks leave nothing behind.
"""

from __future__ import annotations

import datetime as dt
import itertools
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from taichi_chaff.errors import ConfigError


def check_writable(path: str | os.PathLike, what: str = "-o") -> Path:
    """``path`` can be made and written: its nearest existing ancestor (or itself) is a
    directory this process can write in, tried with a probe that is removed again."""
    path = Path(path)
    target = place = path.absolute()
    while not os.path.lexists(place):
        place = place.parent
    if not place.is_dir():
        where = "exists and is" if place == target else f"{place} is"
        raise ConfigError(f"{what} {path}: {where} not a directory")
    refused = f"{what} {path}: cannot write in {place}"
    if not os.access(place, os.W_OK | os.X_OK):
        raise ConfigError(f"{refused} (permission denied)")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".probe-", dir=place))
    except OSError as exc:
        raise ConfigError(f"{refused} ({exc.strerror})") from None
    return path


def check_output_dir(path: str | os.PathLike, what: str = "-o", resume: str | None = None) -> Path:
    """``path`` as a command's output directory: new or empty, and writable. ``resume``
    names the file that marks a directory of the same command's, which it resumes in."""
    path = check_writable(path, what)
    if path.is_dir() and any(path.iterdir()) and not (resume and (path / resume).is_file()):
        mine = f" and holds no {resume} to resume from" if resume else ""
        raise ConfigError(f"{what} {path}: exists, is not empty{mine}; choose a new or empty directory")
    return path


def taken(path: str | os.PathLike, what: str = "-o") -> ConfigError:
    """The error of an output directory that another process took after it was checked."""
    return ConfigError(f"{what} {path}: holds the files of another run or process (taken since "
                       "it was checked); choose a new or empty directory")


def open_first(path: str | os.PathLike, what: str = "-o", **kwargs):
    """The first file a command writes in its output directory, made exclusively (the
    directory too, if new): of two processes given the same new or empty directory, one
    wins, and the other gets ``taken``. ``kwargs`` go to ``open``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        return open(path, "x", **kwargs)
    except FileExistsError:
        raise taken(path.parent, what) from None


def check_output_file(path: str | os.PathLike, what: str = "-o") -> Path:
    """``path`` as a command's output file: not a directory, writable (it is replaced)."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{what} {path}: is a directory; give a file name")
    if not path.exists():
        return check_writable(path, what)
    if not os.access(path, os.W_OK):
        raise ConfigError(f"{what} {path}: cannot write the file (permission denied)")
    return path


def _stamp() -> str:
    return dt.datetime.now().strftime("%Y%m%d-%H%M%S")


@contextmanager
def claim_run_dir(root: str | os.PathLike = "runs") -> Iterator[Path]:
    """A new run directory ``root/<timestamp>[-k]``, made atomically (``mkdir`` retried
    with the next suffix), so runs started in the same second get distinct ones. If the
    body fails and leaves it empty, it is removed again, and ``root`` if made here."""
    root = check_writable(root, "default -o")
    made_root = not root.exists()
    root.mkdir(parents=True, exist_ok=True)
    stamp = _stamp()
    for k in itertools.count():
        path = root / (f"{stamp}-{k}" if k else stamp)
        try:
            path.mkdir()
            break
        except FileExistsError:
            continue
    try:
        yield path
    except BaseException:
        with suppress(OSError):  # rmdir removes only an empty directory
            path.rmdir()
            if made_root:
                root.rmdir()
        raise
