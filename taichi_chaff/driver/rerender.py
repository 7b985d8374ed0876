"""Re-render a finished run's camera frames from its snapshots, bit for bit.

Nothing is deleted before its replacement is ready: the snapshots are read and
checked first, the frames are written into a hidden sibling of ``frames/``, and each
camera's folder is swapped in only once every frame of the render is written.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from taichi_chaff.driver.schedule import schedule
from taichi_chaff.errors import ConfigError
from taichi_chaff.render.renderer import Renderer
from taichi_chaff.scenario.load import load_scenario


class Snapshots:
    """A run's snapshots.h5 opened for reading: ``t`` read at once, the rows on demand. A
    missing, truncated or unreadable file, on opening or while a row is read, is a
    one-line ``ConfigError`` naming it."""

    FIELDS = ("t", "pos", "triad")

    def __init__(self, h5: Path):
        import h5py

        self.path = h5
        if not h5.is_file():
            raise ConfigError(f"{h5.parent}: no snapshots.h5 to render from (output.snapshots was false)")
        self._f = self._read(lambda: h5py.File(h5, "r"))
        missing = [k for k in self.FIELDS if k not in self._f]
        if missing:
            self.close()
            raise ConfigError(f"{h5}: not a snapshot file (no {', '.join(missing)} dataset)")
        self.t = self._read(lambda: self._f["t"][:])
        if any(self._f[k].shape[0] != len(self.t) for k in self.FIELDS):
            self.close()
            raise ConfigError(f"{h5}: its datasets have different numbers of rows (a truncated file)")

    def _read(self, read):
        try:
            return read()
        except (OSError, KeyError, ValueError) as exc:  # h5py's errors for damaged files
            raise ConfigError(f"{self.path}: cannot read the snapshots "
                              f"({str(exc).splitlines()[0]})") from None

    def row(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Positions and triads of row ``k``."""
        return self._read(lambda: (self._f["pos"][k], self._f["triad"][k]))

    def close(self) -> None:
        self._f.close()


def render_run(run_dir: str | Path, camera: str | None = None, arch: str = "cpu",
               threads: int | None = None, out_dir: str | Path | None = None) -> int:
    """Re-render a finished run's frames from snapshots.h5 and config.yaml into
    ``out_dir`` (default: the run directory); returns the number of frames written.

    The old frames of a re-rendered camera are replaced only after the new ones are all
    written; on any failure they are left as they were."""
    run_dir = Path(run_dir)
    cfg = run_dir / "config.yaml"
    if not cfg.is_file():
        raise ConfigError(f"{run_dir}: not a run directory (no config.yaml)")
    sc = load_scenario(cfg)
    names = [c.name for c in sc.cameras]
    if not names:
        raise ConfigError(f"{cfg}: the scenario has no cameras")
    if camera is not None and camera not in names:
        raise ConfigError(f"--camera {camera}: no such camera (the run has {', '.join(names)})")
    chosen = [i for i, n in enumerate(names) if camera in (None, n)]
    due = schedule(sc).frames
    frames = Path(out_dir or run_dir) / "frames"
    snaps = Snapshots(run_dir / "snapshots.h5")
    try:
        renderer = Renderer(sc, arch, threads, chosen)
        frames.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".frames-", dir=frames.parent))
        try:
            count = _render_into(tmp, renderer, snaps, due, chosen, sc.time.dt_s)
            _swap_in(tmp, frames, [names[i] for i in chosen])
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    finally:
        snaps.close()
    return count


def _render_into(root: Path, renderer: Renderer, snaps: Snapshots, due: dict, chosen: list[int],
                 dt: float) -> int:
    writer = renderer.frame_writer(root)
    count = 0
    try:
        for i, t, counts in renderer.pre_launch(*snaps.row(0), chosen):
            writer.write(i, t, counts)
            count += 1
        for row, t in enumerate(snaps.t):
            cams = [i for i in due.get(int(round(t / dt)), []) if i in chosen]
            if cams:
                for i, counts in renderer.frames(*snaps.row(row), float(t), cams).items():
                    writer.write(i, float(t), counts)
                    count += 1
    finally:
        writer.close()
    return count


def _swap_in(new_root: Path, frames: Path, cameras: list[str]) -> None:
    """Move each camera's folder from ``new_root`` to ``frames/``, the old one aside first."""
    frames.mkdir(exist_ok=True)
    for name in cameras:
        old, new = frames / name, new_root / name
        aside = new_root / f".old-{name}"
        if old.exists():
            old.rename(aside)
        new.rename(old)
