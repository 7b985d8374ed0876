"""A simulated cloud measured in its own cameras' frames, as ``compare`` measures footage
(docs/prediction.md, "Image-based extents"; docs/compare.md).

Each scenario camera is described as the footage's camera (``camera_spec``: the range to
the launch point along its axis, its lens, pitch and frame rate, the carrier's direction
in its image, the launch point's pixel). Its frames of the cloud are rendered
(``render.Renderer``) over a background of frames with every foil hidden
(``compare.hidden_background``), segmented by ``segment.Segmenter`` at the defaults with
no carrier to track (as ``compare --run`` segments a run's rendering) and measured by
``compare.measure``; ``positions.position_extents`` measures the foils detected above
each frame's detection level from their positions, the measurement's own reference.
"""

from __future__ import annotations

import numpy as np

from taichi_chaff.footage.compare import BACKGROUND_RENDERS, hidden_background, measure
from taichi_chaff.footage.positions import position_extents
from taichi_chaff.footage.readers import CameraSpec, valid_region
from taichi_chaff.footage.segment import Segmenter
from taichi_chaff.render.camera_file import geometry

MEASURES = ("x_len", "y_len", "x_span_1_99", "y_span_1_99")  # of compare.measure and position_extents


def camera_spec(sc, sight) -> CameraSpec:
    """The footage's description of camera ``sight`` (a ``render.renderer.Sight``) of
    scenario ``sc`` (``render.camera_file.geometry``)."""
    return CameraSpec(**geometry(sc, sight))


class CameraMeter:
    """Camera ``index`` of a renderer: each frame rendered, segmented and measured."""

    def __init__(self, renderer, index: int, triad: np.ndarray):
        self.renderer, self.index = renderer, index
        self.cam = cam = renderer.scenario.cameras[index]
        self.spec = camera_spec(renderer.scenario, renderer.cams[index])
        self.valid = valid_region(self.spec, (cam.resolution[1], cam.resolution[0]))
        times = [cam.start_s + k / cam.frame_rate_hz for k in range(BACKGROUND_RENDERS)]
        background = hidden_background(renderer, index, triad, times)
        self.segmenter = Segmenter(background, self.valid, self.spec.segment, track=False)

    def measure(self, pos: np.ndarray, triad: np.ndarray, t: float) -> dict[str, float]:
        """``img_<measure>``: of the frame at time t; ``pos_<measure>``: of the foils it
        detects, from their positions, at the frame's detection level."""
        frame = self.renderer.frames(pos, triad, t, [self.index])[self.index].astype(np.float32)
        cut = self.segmenter.segment(frame, self.cam.frame_index(t))
        img = measure(cut, self.spec)
        ref = position_extents(self.renderer, self.index, self.spec, pos, triad, t, cut.level, self.valid)
        return {**{f"img_{k}": img[k] for k in MEASURES}, **{f"pos_{k}": ref[k] for k in MEASURES}}


def image_extents(sc, times: np.ndarray, snapshots: list, cameras_at: list[list[int]],
                  arch: str = "cpu", threads: int | None = None) -> dict[str, np.ndarray]:
    """Per camera of ``sc`` and measure: ``img_<camera>_<measure>`` of its frames and
    ``pos_<camera>_<measure>`` of its detected foils at each of ``times`` (``snapshots``:
    the cloud states there; ``cameras_at``: the indices of the cameras that take a frame
    at each); NaN where a camera takes none."""
    from taichi_chaff.render.renderer import Renderer, check_views
    from taichi_chaff.scenario.load import load_scenario

    check_views(sc, snapshots[0].pos)
    renderer = Renderer(load_scenario(sc, ["carrier.signature.enabled=false"]), arch, threads)  # foils only
    triad0 = snapshots[0].triad()
    meters = {i: CameraMeter(renderer, i, triad0) for i in range(len(sc.cameras))}
    table = {f"{kind}_{cam.name}_{k}": np.full(len(times), np.nan)
             for cam in sc.cameras for kind in ("img", "pos") for k in MEASURES}
    for row, (t, state, due) in enumerate(zip(times, snapshots, cameras_at)):
        triad = state.triad()
        for i in due:
            for key, value in meters[i].measure(state.pos, triad, float(t)).items():
                kind, k = key.split("_", 1)
                table[f"{kind}_{sc.cameras[i].name}_{k}"][row] = value
    return table
