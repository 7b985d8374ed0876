"""The round trip of docs/compare.md: a run's own camera frames measured by ``compare``
at its defaults, against the extents of the foils each frame detects, from their
positions (``positions.run_extents``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from taichi_chaff.footage.compare import compare
from taichi_chaff.footage.positions import run_extents
from taichi_chaff.footage.readers import CameraSpec, load_camera
from taichi_chaff.scenario.load import load_scenario

MEASURES = ("x_len", "y_len", "x_span_1_99", "y_span_1_99")


@dataclass
class RoundTrip:
    """One camera's round trip: compare's rows and the positions' extents (``truth``) at
    the same frames, their times since the launch the frames were written with."""

    camera: str
    spec: CameraSpec
    launch: int  # the launch frame written with the frames (compare finds its own)
    rows: list[dict[str, float]]
    truth: list[dict[str, float]]
    times: np.ndarray

    def errors(self, from_s: float = 0.0) -> np.ndarray:
        """Relative errors of compare's MEASURES against the positions' (frame x measure),
        from ``from_s`` after the launch on."""
        return np.array([[r[c] / p[c] - 1.0 for c in MEASURES]
                         for r, p, t in zip(self.rows, self.truth, self.times) if t >= from_s])


def round_trip(run_dir: str | Path, work: str | Path) -> dict[str, RoundTrip]:
    """Per camera of the run directory: ``compare`` on its frames, through the camera file
    written with them with ``launch_frame: auto`` (compare finds the launch), its outputs in
    ``work``; and the detected foils' extents from their positions at the same frames."""
    run_dir, work = Path(run_dir), Path(work)
    out = {}
    for index, cam in enumerate(load_scenario(run_dir / "config.yaml").cameras):
        folder = run_dir / "frames" / cam.name
        written = yaml.safe_load((folder / "camera.yaml").read_text())
        launch = written.pop("launch_frame")
        camera = work / f"{cam.name}.yaml"
        camera.write_text(yaml.safe_dump(written))  # launch_frame: auto
        table = compare(folder, camera, out=work / cam.name)
        rows = [{k: float(v) for k, v in r.items()} for r in _rows(table / "compare.csv")]
        spec = load_camera(camera)
        times = np.array([(r["frame"] - launch) / cam.frame_rate_hz for r in rows])
        truth = run_extents(run_dir, index, spec, times, [r["level"] for r in rows])
        out[cam.name] = RoundTrip(cam.name, spec, launch, rows, truth, times)
    return out


def _rows(path: Path) -> list[dict[str, str]]:
    import csv

    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))
