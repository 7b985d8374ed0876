"""Re-render a finished run's camera frames from its snapshots, bit for bit."""

from __future__ import annotations

from pathlib import Path

from taichi_chaff.driver.schedule import schedule
from taichi_chaff.errors import ConfigError
from taichi_chaff.render.renderer import Renderer
from taichi_chaff.scenario.load import load_scenario


def render_run(run_dir: str | Path, camera: str | None = None, arch: str = "cpu",
               threads: int | None = None, out_dir: str | Path | None = None) -> int:
    """Re-render a finished run's frames from snapshots.h5 and config.yaml into
    ``out_dir`` (default: the run directory); returns the number of frames written."""
    import h5py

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
    h5 = run_dir / "snapshots.h5"
    if not h5.is_file():
        raise ConfigError(f"{run_dir}: no snapshots.h5 to render from (output.snapshots was false)")
    due = schedule(sc).frames
    renderer = Renderer(sc, arch, threads, chosen)
    writer = renderer.frame_writer(Path(out_dir or run_dir) / "frames")
    count = 0
    try:
        with h5py.File(h5, "r") as f:
            for i, t, counts in renderer.pre_launch(f["pos"][0], f["triad"][0], chosen):
                writer.write(i, t, counts)
                count += 1
            for row, t in enumerate(f["t"][:]):
                cams = [i for i in due.get(int(round(t / sc.time.dt_s)), []) if i in chosen]
                if cams:
                    frames = renderer.frames(f["pos"][row], f["triad"][row], float(t), cams)
                    for i, counts in frames.items():
                        writer.write(i, float(t), counts)
                        count += 1
    finally:
        writer.close()
    return count
