"""The one place that starts Taichi, and the typed runtime it returns.

``init`` starts Taichi for an arch, a precision and a thread count, and returns a
:class:`Runtime` that carries the precision's vector, matrix and struct types. The
kernels' data-oriented classes take it when they are built, so no type is bound
before Taichi starts (docs/architecture.md, "The runtime").

Device objects are owned by one object at a time: ``Runtime.lend`` hands out a
pooled field set (compiled kernels included) or makes one, and takes it back for
the next owner of the same shape when the owner is given back or collected, so a
sweep of many short runs compiles once.

``Runtime.first_launch`` tells whether a set of kernels will compile at its first
launch: Taichi's offline cache holds what this machine has compiled, and a marker file
beside it (``MARKER``) the kernel sets taichi-chaff has launched with it, with the
seconds their first launch took. With notes on (``heartbeat.notes_on``: the command line,
unless ``-q``) a set that will compile is announced on stderr before it does, once a process.
"""

from __future__ import annotations

import contextlib
import gc
import hashlib
import importlib.util
import io
import json
import os
import sys
import time
import weakref
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import taichi as ti

from taichi_chaff.errors import UserError
from taichi_chaff.heartbeat import notes_on

ARCHS = {"cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan, "auto": None}
_CPU_NAMES = {"x64", "arm64"}
POOL_SIZE = 8  # idle field sets kept per runtime
MARKER = "taichi_chaff_kernels.json"  # in Taichi's offline cache directory
COMPILE_GUESS_S = 10.0  # the first estimate of a compilation, before one was measured here (warmup: 10.7 s)
NOTICE = "compiling kernels for this machine (first run of these settings, about {:.0f} s)..."
_shown = []  # the notice, once it was given in this process


class ArchError(UserError, RuntimeError):
    """The requested device is not available (Taichi would fall back silently)."""


class RuntimeInUse(RuntimeError):
    """``init`` with other settings while objects on the current runtime are alive."""


@dataclass(eq=False)
class Runtime:
    """A started Taichi runtime: its settings and the types of its precision."""

    requested: str  # the arch asked for: cpu | cuda | vulkan | auto
    arch: str  # the arch Taichi runs on, as Taichi names it (x64, cuda, ...)
    precision: str  # f64 | f32
    threads: int | None
    float: object = field(init=False)  # ti.f64 or ti.f32
    np_float: type = field(init=False)
    _pool: dict = field(default_factory=dict, init=False, repr=False)
    _built: dict = field(default_factory=dict, init=False, repr=False)
    _owners: weakref.WeakKeyDictionary = field(default_factory=weakref.WeakKeyDictionary,
                                                 init=False, repr=False)
    _launched: set = field(default_factory=set, init=False, repr=False)  # FirstLaunch digests

    def __post_init__(self):
        self.float = ti.f64 if self.precision == "f64" else ti.f32
        self.np_float = np.float64 if self.precision == "f64" else np.float32
        self.vec2 = ti.types.vector(2, self.float)
        self.vec3 = ti.types.vector(3, self.float)
        self.vec4 = ti.types.vector(4, self.float)
        self.mat3 = ti.types.matrix(3, 3, self.float)

    def struct(self, **members):
        """A struct type; members given as ``float`` take this runtime's precision."""
        return ti.types.struct(**{k: self.float if v is float else v for k, v in members.items()})

    def array(self, dtype, ndim: int = 1):
        """An ndarray argument type (``float`` = this precision)."""
        return ti.types.ndarray(dtype=self.float if dtype is float else dtype, ndim=ndim)

    def once(self, key, make):
        """``make(self)``, built once per runtime: kernels whose types need the precision."""
        if key not in self._built:
            self._built[key] = make(self)
        return self._built[key]

    def first_launch(self, what: str, key) -> FirstLaunch:
        """The first launch of the kernel set ``key`` (hashable, stable across processes:
        shapes, compile-time arguments, field ids) of kind ``what``; see ``FirstLaunch``."""
        return FirstLaunch(self, what, key)

    def lend(self, owner, key=None, make=None):
        """Register ``owner`` as living on this runtime (``init`` will not reset under
        it) and, with ``make``, hand it a device object for ``key`` that no one else
        holds: a pooled one, or ``make()``. The object returns to the pool when the
        owner is given back (``give_back``) or collected."""
        free = self._pool.get(key) if make else None
        obj = free.pop() if free else make() if make else None
        self._owners[owner] = weakref.finalize(owner, self._release, key, obj)
        return obj

    def give_back(self, owner) -> None:
        fin = self._owners.pop(owner, None)
        if fin is not None:
            fin()

    def _release(self, key, obj) -> None:
        if obj is not None and sum(len(v) for v in self._pool.values()) < POOL_SIZE:
            self._pool.setdefault(key, []).append(obj)


def _kernel_sources() -> str:
    """Digest of the Taichi code (``kernels/``): another version compiles anew."""
    h = hashlib.sha256()
    where = importlib.util.find_spec("taichi_chaff.kernels").submodule_search_locations[0]
    for p in sorted(Path(where).glob("*.py")):
        h.update(p.read_bytes())
    return h.hexdigest()


def marker_path() -> Path:
    return Path(ti.lang.impl.current_cfg().offline_cache_file_path) / MARKER


def _read_marker() -> dict:
    try:
        return json.loads(marker_path().read_text())
    except (OSError, ValueError):
        return {}


class FirstLaunch:
    """Whether a kernel set will compile (``compiles``: neither launched in this process
    nor found in the marker of Taichi's offline cache), announced on stderr when it will
    and notes are on. ``launch(name)`` goes around each launch of the set's kernels: the
    first launch of each name is timed, and the set recorded in the marker with the sum.
    The marker can only miss what Taichi's cache has evicted since (a cache past its size
    limit drops the least recently used kernels)."""

    def __init__(self, rt: Runtime, what: str, key):
        self.rt, self.what, self.seconds, self._timed = rt, what, 0.0, set()
        text = repr((ti.__version__, _kernel_sources(), rt.arch, rt.precision, rt.threads, what, key))
        self.digest = hashlib.sha256(text.encode()).hexdigest()
        marker = _read_marker()
        self.compiles = self.digest not in rt._launched and self.digest not in marker
        if self.compiles and notes_on() and not _shown:
            seen = [v["seconds"] for v in marker.values() if v.get("what") == what]
            print(NOTICE.format(max(seen, default=COMPILE_GUESS_S)), file=sys.stderr, flush=True)
            _shown.append(True)

    @contextlib.contextmanager
    def launch(self, name: str):
        if not self.compiles or name in self._timed:
            yield
            return
        t0 = time.perf_counter()
        yield
        self.seconds += time.perf_counter() - t0
        self._timed.add(name)
        self.rt._launched.add(self.digest)
        marker = _read_marker()
        marker[self.digest] = {"what": self.what, "seconds": round(self.seconds, 2)}
        path = marker_path()
        tmp = path.with_name(f"{path.name}.{os.getpid()}")
        with contextlib.suppress(OSError):  # a read-only cache: the note comes again next time
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp.write_text(json.dumps(marker, indent=1))
            os.replace(tmp, path)


_current: Runtime | None = None


def init(arch: str = "cpu", precision: str = "f64", threads: int | None = None) -> Runtime:
    """Start Taichi, or return the running runtime if it has these settings.

    Other settings restart Taichi, which is refused (``RuntimeInUse``) while a
    simulation or renderer of the running one is alive.
    """
    global _current
    if _current is not None:
        if (_current.requested, _current.precision, _current.threads) == (arch, precision, threads):
            return _current
        gc.collect()  # owners only held by reference cycles are gone after this
        if len(_current._owners):
            raise RuntimeInUse(
                f"Taichi runs with arch={_current.requested}, precision={_current.precision}, "
                f"threads={_current.threads}; {len(_current._owners)} simulation(s) or "
                f"renderer(s) still use it, so it cannot restart with arch={arch}, "
                f"precision={precision}, threads={threads}")
        _current = None
        ti.reset()
    # IEEE arithmetic as written (no fast-math reassociation or contraction: the results do not
    # depend on how the code branches, or on the next options), and without Taichi's CFG pass
    # and its advanced optimisations, which took most of the compile time for no measurable
    # speed: LLVM optimises the code after them (docs/performance.md, "Compilation")
    kwargs = dict(default_fp=ti.f64 if precision == "f64" else ti.f32,
                  log_level=ti.ERROR, offline_cache=True, fast_math=False, cfg_optimization=False,
                  advanced_optimization=False)
    if ARCHS[arch] is not None:
        kwargs["arch"] = ARCHS[arch]
    if threads:
        kwargs["cpu_max_num_threads"] = threads
    with contextlib.redirect_stdout(io.StringIO()):  # ti.init prints the arch to stdout
        ti.init(**kwargs)
    got = ti.lang.impl.current_cfg().arch.name
    if arch == "cpu" and got not in _CPU_NAMES or arch in ("cuda", "vulkan") and got != arch:
        ti.reset()
        raise ArchError(f"--arch {arch}: not available here (Taichi started on {got})")
    _current = Runtime(arch, got, precision, threads)
    return _current
