"""taichi-chaff: clouds of burning chaff from surface-type infrared decoys.

The Python API (docs/api.md): ``run``, ``predict``, ``sweep``, ``calibrate``, ``compare``
and ``render``, as the commands of the same names, and ``open_run`` to read a run
directory back; ``RunResult``, ``Prediction`` and ``Fit`` are what they return. A
scenario is a YAML path, the name of a shipped one (``"aircraft_0p8ma"``), a dict laid
over the embedded sled scenario, or None for that scenario.
"""

import os
import sys
import types

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
os.environ.setdefault("TI_LOG_LEVEL", "error")
# OpenCV's and its FFmpeg's own messages (a file that is no video, a codec missing): what
# they mean reaches the user as the project's one line
os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # AV_LOG_QUIET

from taichi_chaff.errors import ConfigError, RunWarning, UserError  # noqa: E402
from taichi_chaff.version import __version__  # noqa: E402

API = ("Fit", "Prediction", "RunResult", "calibrate", "compare", "open_run", "predict", "render",
       "run", "sweep")  # from taichi_chaff.api, imported on first use (the CLI starts without it)
__all__ = ["ConfigError", "RunWarning", "UserError", "__version__", *API]


def __getattr__(name: str):
    if name in API:
        from taichi_chaff import api

        return getattr(api, name)
    raise AttributeError(f"module 'taichi_chaff' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)


class _Package(types.ModuleType):
    """The package, whose ``render`` is the API's function even once the subpackage of the
    same name is imported (which sets the attribute; it is found by its full name in
    ``sys.modules``, as ``from taichi_chaff.render.frames import ...`` finds it)."""

    @property
    def render(self):
        from taichi_chaff.api import render

        return render

    @render.setter
    def render(self, value) -> None:
        pass


sys.modules[__name__].__class__ = _Package
