"""``taichi-chaff compare``: measure the cloud in test footage, optionally against a run.

Every frame from launch on is segmented (``segment.Segmenter``) and measured in metres
at the track's range; with a run directory its snapshots are rendered through the same
camera (``render.Renderer``), measured the same way and compared frame by frame (IoU of
the masks, normalised cross-correlation of the frames and of their smoothed detection
maps), and the run's foils are measured from their positions (``positions``). All the
work is done before the output folder is created, so bad input writes nothing.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from taichi_chaff.errors import ConfigError
from taichi_chaff.footage.intensity import intensity_from_counts
from taichi_chaff.footage.positions import position_extents, weighted_span
from taichi_chaff.footage.readers import CameraSpec, load_camera, read_footage, valid_region
from taichi_chaff.footage.segment import Cut, Segmenter
from taichi_chaff.outdir import check_output_dir, open_first
from taichi_chaff.plots.compare import plot_extents
from taichi_chaff.progress import Display

if TYPE_CHECKING:
    from taichi_chaff.render.renderer import Renderer

OUTPUTS = ("compare.csv", "extents.png", "montage.png", "report.md")  # what compare writes
COLUMNS = ("t", "frame", "x_len", "y_len", "x_span_1_99", "y_span_1_99", "x_c", "y_c", "area_m2", "signal",
           "detections", "level", "intensity_w_sr", "carrier_tracked")
POS_COLUMNS = ("pos_x_len", "pos_y_len", "pos_x_span_1_99", "pos_y_span_1_99", "pos_foils",
               "pos_intensity_w_sr")
SIM_COLUMNS = tuple(f"sim_{c}" for c in COLUMNS[2:-1]) + POS_COLUMNS + ("iou", "ncc", "ncc_density")
BACKGROUND_RENDERS = 4  # frames rendered with every chaff hidden: the run's background
MONTAGE_FRAMES = 8
STRETCH = (1.0, 99.9)  # percentiles of each montage tile shown as black and white
ASINH = 10.0  # softening of the montage's asinh stretch
FONT = cv2.FONT_HERSHEY_SIMPLEX


def measure(cut: Cut, spec: CameraSpec) -> dict[str, float]:
    """Of a segmented frame, in metres from the launch point along the track and up: the
    envelope of the cloud pixels (pixel-centre range plus one pixel's footprint), the 1-99 %
    span and the centroid of their signal; the mask's area (m^2), the summed signal over
    the detections' footprints (counts x pixels), the number of detections and the
    detection level (counts); with the camera's gain, the excess radiant intensity (W/sr)
    of the mask and the detections' footprints (docs/rendering.md, "Radiant intensity");
    ``carrier_tracked`` (1, 0, NaN without a carrier). A frame where the carrier's track is
    lost is not measured: every measure NaN."""
    out = _measure(cut, spec)
    if cut.carrier_tracked == 0:
        out = {k: np.nan for k in out}
    return dict(out, carrier_tracked=cut.carrier_tracked)


def _measure(cut: Cut, spec: CameraSpec) -> dict[str, float]:
    m = spec.metres_per_px
    rows, cols = np.nonzero(cut.pixels)
    out = dict(area_m2=np.count_nonzero(cut.mask) * m * m, signal=float(cut.resid[cut.above].sum()),
               detections=float(len(cut.peaks)), level=cut.level, intensity_w_sr=np.nan)
    if spec.gain_counts_per_w_m2_sr is not None:
        out["intensity_w_sr"] = intensity_from_counts(cut.resid, cut.mask | cut.above, spec)
    if not len(rows):
        return dict(out, x_len=0.0, y_len=0.0, x_span_1_99=0.0, y_span_1_99=0.0, x_c=np.nan, y_c=np.nan)
    pts = np.stack([cols + 0.5, rows + 0.5], axis=1) - spec.origin(cut.pixels.shape)
    w = np.maximum(cut.resid[rows, cols], 0.0)
    for name, axis in zip("xy", spec.axes()):
        s = pts @ axis
        out[f"{name}_len"] = (np.ptp(s) + np.abs(axis).sum()) * m  # + one pixel's footprint
        out[f"{name}_span_1_99"] = weighted_span(s, w) * m
        out[f"{name}_c"] = (s @ w / w.sum() if w.sum() > 0 else s.mean()) * m
    return out


def iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.count_nonzero(a | b)
    return np.count_nonzero(a & b) / union if union else np.nan


def ncc(a: np.ndarray, b: np.ndarray) -> float:
    """Zero-mean normalised cross-correlation of two equal-size images."""
    if a.std() == 0 or b.std() == 0:
        return np.nan
    return float(cv2.matchTemplate(a.astype(np.float32), b.astype(np.float32),
                                   cv2.TM_CCOEFF_NORMED)[0, 0])


def density(cut: Cut, scale_px: float) -> np.ndarray:
    """The cloud pixels smoothed by a Gaussian of sigma ``scale_px``: a map of where the
    detections lie that two scatters of separate foils share when their foils differ."""
    return cv2.GaussianBlur(cut.pixels.astype(np.float32), (0, 0), max(scale_px, 1.0))


def find_launch(frames: np.ndarray, valid: np.ndarray, spec: CameraSpec) -> int:
    """First frame after the first ``background_frames`` with a cloud outside the carrier."""
    nb = spec.segment.background_frames
    if len(frames) > nb:
        seg = Segmenter(frames[:nb], valid, spec.segment)
        for j in range(nb, len(frames)):
            if seg.segment(frames[j], j).pixels.any():
                return j
    raise ConfigError(f"no launch found: no cloud appears after the first {nb} frames "
                      "(set launch_frame in the camera YAML)")


def camera_for(spec: CameraSpec, shape: tuple[int, int], launch_m) -> dict:
    """Renderer camera that sees the track as the footage's does: at range_m on the +z
    side, rolled so that +x runs along track_direction_deg, the launch point at launch_px,
    with the footage's detector gain and offset where the camera YAML gives them."""
    a = np.radians(spec.track_direction_deg)
    up = np.array([np.sin(a), np.cos(a), 0.0])
    right, down = np.array([np.cos(a), -np.sin(a), 0.0]), np.array([-np.sin(a), -np.cos(a), 0.0])
    du, dv = spec.origin(shape) - 0.5 * np.array([shape[1], shape[0]])
    aim = np.asarray(launch_m, float) - (du * right + dv * down) * spec.metres_per_px
    return dict(name="compare", position_m=(aim + [0.0, 0.0, spec.range_m]).tolist(),
                look_at_m=aim.tolist(), up=up.tolist(), resolution=[shape[1], shape[0]],
                focal_length_m=spec.focal_length_m, pixel_pitch_m=spec.pixel_pitch_m,
                frame_rate_hz=spec.frame_rate_hz,
                output=dict(preview_every=0, mp4=False, ffv1=False),
                detector={k: v for k in ("gain_counts_per_w_m2_sr", "offset_counts")
                          if (v := getattr(spec, k)) is not None})


def check_run(run_dir: str | Path) -> Path:
    run_dir = Path(run_dir)
    for name in ("config.yaml", "snapshots.h5"):
        if not (run_dir / name).is_file():
            raise ConfigError(f"--run {run_dir}: no {name} (a run directory with snapshots is needed)")
    return run_dir


@dataclass
class RunFrames:
    """A run rendered through the footage camera, keyed by the footage frame each snapshot
    falls on (time aligned at launch)."""

    frames: dict[int, np.ndarray]  # counts
    states: dict[int, tuple[np.ndarray, np.ndarray, float]]  # positions, triads, time
    background: np.ndarray  # frames with every chaff hidden
    renderer: Renderer


def render_as_footage(run_dir: Path, spec: CameraSpec, shape: tuple[int, int], launch: int, n: int,
               arch: str = "cpu") -> RunFrames:
    """The run's snapshots that fall on footage frames, rendered, and background frames."""
    import h5py

    from taichi_chaff.render.renderer import Renderer
    from taichi_chaff.scenario.load import load_scenario

    data = load_scenario(run_dir / "config.yaml").model_dump()
    data["cameras"] = [camera_for(spec, shape, data["launcher"]["position_m"])]
    data["carrier"]["signature"]["enabled"] = False  # the foils only: the footage's carrier is excluded
    sc = load_scenario(data)
    r = Renderer(sc, arch)
    fps, frames, states = spec.frame_rate_hz, {}, {}
    with h5py.File(run_dir / "snapshots.h5", "r") as f:
        times, triad0 = f["t"][:], f["triad"][0]
        for row, t in enumerate(times):
            k = int(round(t * fps))
            if abs(k - t * fps) < 0.25 and launch + k < n and launch + k not in frames:
                states[launch + k] = (f["pos"][row], f["triad"][row], float(t))
                frames[launch + k] = r.frames(*states[launch + k])[0].astype(np.float32)
    bg = hidden_background(r, 0, triad0, [k / fps for k in range(BACKGROUND_RENDERS)])
    return RunFrames(frames, states, bg, r)


def hidden_background(r: Renderer, index: int, triad: np.ndarray, times: list[float]) -> np.ndarray:
    """Camera ``index``'s frames at ``times`` with every foil hidden 1 m behind it (not
    drawn): a rendering's background frames for the ``Segmenter``, float32."""
    from taichi_chaff.render.renderer import camera_basis

    cam = r.scenario.cameras[index]
    behind = np.asarray(cam.position_m) - camera_basis(cam)[0]
    hidden = np.repeat(behind[None], len(triad), axis=0)
    return np.stack([r.frames(hidden, triad, t, [index])[index] for t in times]).astype(np.float32)


def against_run(cut: Cut, sim_cut: Cut, run: RunFrames, j: int, valid: np.ndarray,
                spec: CameraSpec) -> dict[str, float]:
    """The run at footage frame j: its rendering measured as the footage (``sim_*``), its
    foils above the rendering's detection level from their positions (``pos_*``), the IoU
    of the two masks, and the NCC of the two frames and of their detection maps smoothed at
    the footage's mask radius."""
    region = valid & ~cut.excluded
    pos = position_extents(run.renderer, 0, spec, *run.states[j], sim_cut.level, region)
    pos["intensity_w_sr"] = run.renderer.intensity(0, *run.states[j]).row(run.states[j][2])["intensity_w_sr"]
    scale = cut.mask_px
    return dict({f"sim_{k}": v for k, v in _measure(sim_cut, spec).items()},
                **{f"pos_{k}": v for k, v in pos.items()},
                iou=iou(cut.mask, sim_cut.mask), ncc=ncc(cut.resid * region, sim_cut.resid * region),
                ncc_density=ncc(density(cut, scale), density(sim_cut, scale)))


def stretch(img: np.ndarray) -> np.ndarray:
    """8-bit grey of a frame scaled on its own: its STRETCH percentiles black and white,
    asinh between (faint foils brighter, the bright ones not saturated)."""
    lo, hi = np.percentile(img, STRETCH)
    x = np.clip((img - lo) / max(hi - lo, 1e-9), 0.0, 1.0)
    return np.rint(np.arcsinh(ASINH * x) / np.arcsinh(ASINH) * 255.0).astype(np.uint8)


def _tile(img: np.ndarray, masks: list[tuple[np.ndarray, tuple]], t: float) -> np.ndarray:
    """Montage tile: a residual frame stretched, mask outlines in the given BGR colours, time."""
    out = cv2.cvtColor(stretch(img), cv2.COLOR_GRAY2BGR)
    for mask, colour in masks:
        contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                       cv2.CHAIN_APPROX_NONE)
        cv2.drawContours(out, contours, -1, colour, 1)
    _label(out, [f"t = {t:.3f} s"], float(np.clip(out.shape[0] / 800.0, 0.4, 1.0)))
    return out


def _label(img: np.ndarray, lines: list[str], scale: float) -> int:
    """White lines of text on a black box at the top left, shrunk to fit the width; the
    box's height."""
    scale *= min(1.0, 0.95 * (img.shape[1] - 10) / max(cv2.getTextSize(s, FONT, scale, 1)[0][0]
                                                       for s in lines))
    step = cv2.getTextSize("t", FONT, scale, 1)[0][1] + 8
    width = max(cv2.getTextSize(s, FONT, scale, 1)[0][0] for s in lines)
    height = step * len(lines) + 6
    cv2.rectangle(img, (0, 0), (width + 8, height), (0, 0, 0), -1)
    for k, s in enumerate(lines):
        cv2.putText(img, s, (4, step * (k + 1)), FONT, scale, (255, 255, 255), 1, cv2.LINE_AA)
    return height


def montage(tiles: list[np.ndarray], with_sim: bool, columns: int = 4) -> np.ndarray:
    """Tiles in rows of ``columns`` (the last row padded with black) under a caption."""
    blank = np.zeros_like(tiles[0])
    tiles = tiles + [blank] * (-len(tiles) % columns)
    grid = np.vstack([np.hstack(tiles[i:i + columns]) for i in range(0, len(tiles), columns)])
    lines = [f"background-subtracted counts, each tile scaled on its own: percentile {STRETCH[0]:g} "
             f"black, {STRETCH[1]:g} white, asinh stretch (a = {ASINH:g}) between",
             "footage mask cyan" + (", run mask magenta" if with_sim else "") + "; t: time since launch"]
    head = np.zeros_like(grid)
    return np.vstack([head[:_label(head, lines, 1.0) + 1], grid])


def _fmt(v: float) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{v:.3g}"


def _rms(rows: list[dict], a: str, b: str) -> str:
    d = np.array([r[a] - r[b] for r in rows])
    return _fmt(float(np.sqrt(np.nanmean(d**2))) if np.isfinite(d).any() else np.nan)


def _report(rows, spec, seg, launch, auto, footage, run_dir) -> str:
    last = rows[-1]
    car = seg.carrier
    lines = [
        "# Footage comparison", "",
        f"- footage: `{Path(footage).name}`, {len(rows)} frames from launch",
        f"- launch frame: {launch} ({'detected' if auto else 'given'}); "
        f"{spec.metres_per_px:.4g} m per pixel at {spec.range_m:g} m",
        f"- noise sigma of the background frames: {seg.sigma:.3g} counts per pixel, {seg.sigma_f:.3g} "
        f"after the matched filter (FWHM {spec.segment.filter_fwhm_px:g} px); threshold: "
        f"{seg.k:.3g} sigma of each frame's filtered residual, which a one-pixel source "
        f"of {np.median([r['level'] for r in rows]):.3g} counts reaches (median over the frames)",
        "- carrier: " + ("not tracked" if car is None else
                         f"tracked from {np.hypot(*car.vel):.3g} px/frame before launch, excluded; "
                         f"lost in {sum(r['carrier_tracked'] == 0 for r in rows)} frames (not measured)"),
        f"- at t = {last['t']:.3f} s: envelope X {_fmt(last['x_len'])} m, Y {_fmt(last['y_len'])} m; "
        f"1-99 % X {_fmt(last['x_span_1_99'])} m, Y {_fmt(last['y_span_1_99'])} m; "
        f"{last['detections']:.0f} detections; mask area {_fmt(last['area_m2'])} m^2",
        f"- largest envelope: X {_fmt(np.nanmax([r['x_len'] for r in rows]))} m, "
        f"Y {_fmt(np.nanmax([r['y_len'] for r in rows]))} m", "",
    ]
    if spec.gain_counts_per_w_m2_sr is not None:
        peak = max(rows, key=lambda r: np.nan_to_num(r["intensity_w_sr"], nan=-np.inf))
        lines.insert(-1, f"- excess radiant intensity: {_fmt(peak['intensity_w_sr'])} W/sr at most "
                         f"(t = {peak['t']:.3f} s), {_fmt(last['intensity_w_sr'])} W/sr at the end; "
                         "the run's from its foils in `compare.csv` (`pos_intensity_w_sr`)")
    matched = [r for r in rows if np.isfinite(r.get("iou", np.nan))]
    if run_dir is not None:
        lines += [f"## Against the run `{Path(run_dir).name}`", ""]
        if not matched:
            lines += ["No snapshot of the run falls on a footage frame.", ""]
        else:
            lines += [f"- {len(matched)} frames compared (run snapshots on footage frames)",
                      f"- mean IoU of the masks {np.mean([r['iou'] for r in matched]):.3f}; mean NCC "
                      f"of the frames {_fmt(np.nanmean([r['ncc'] for r in matched]))}, of the "
                      f"detection maps {_fmt(np.nanmean([r['ncc_density'] for r in matched]))}",
                      "- RMS run (rendered) - footage: envelope X "
                      f"{_rms(matched, 'sim_x_len', 'x_len')} m, Y {_rms(matched, 'sim_y_len', 'y_len')} m; "
                      f"1-99 % X {_rms(matched, 'sim_x_span_1_99', 'x_span_1_99')} m, "
                      f"Y {_rms(matched, 'sim_y_span_1_99', 'y_span_1_99')} m",
                      "- RMS run (rendered) - run (positions), the measurement's own error: envelope X "
                      f"{_rms(matched, 'sim_x_len', 'pos_x_len')} m, "
                      f"Y {_rms(matched, 'sim_y_len', 'pos_y_len')} m; 1-99 % X "
                      f"{_rms(matched, 'sim_x_span_1_99', 'pos_x_span_1_99')} m, "
                      f"Y {_rms(matched, 'sim_y_span_1_99', 'pos_y_span_1_99')} m", "",
                      "Envelope (m) and per-frame figures; run: rendered / positions.", "",
                      "| t (s) | X footage | X run | Y footage | Y run | IoU | NCC | NCC maps |",
                      "|---|---|---|---|---|---|---|---|"]
            lines += [f"| {r['t']:.3f} | {_fmt(r['x_len'])} | {_fmt(r['sim_x_len'])} / "
                      f"{_fmt(r['pos_x_len'])} | {_fmt(r['y_len'])} | {_fmt(r['sim_y_len'])} / "
                      f"{_fmt(r['pos_y_len'])} | {_fmt(r['iou'])} | {_fmt(r['ncc'])} | "
                      f"{_fmt(r['ncc_density'])} |" for r in matched]
            lines.append("")
    lines += ["Files: `compare.csv` (metres, s; signal in counts x pixels), `extents.png`, "
              "`montage.png` (footage mask cyan, run mask magenta).", ""]
    return "\n".join(lines)


def compare(footage: str | Path, camera: str | Path, out: str | Path = "compare",
            run_dir: str | Path | None = None, arch: str = "cpu", intensity: bool = False,
            quiet: bool = True) -> Path:
    """Measure the footage (and the run), then write compare.csv, plots and report.md.
    ``intensity``: the radiant intensity is required (the camera YAML must give the gain);
    ``quiet=False``: a progress display over the frames (progress.py)."""
    spec = load_camera(camera)
    if intensity and spec.gain_counts_per_w_m2_sr is None:
        raise ConfigError(f"--camera {camera}: gain_counts_per_w_m2_sr is needed for --intensity "
                          "(counts per W m^-2 sr^-1 of the detector)")
    frames = read_footage(footage)
    n, shape = len(frames), frames.shape[1:]
    valid = valid_region(spec, shape)
    out = check_output_dir(out)
    run_dir = check_run(run_dir) if run_dir is not None else None
    auto = spec.launch_frame == "auto"
    launch = find_launch(frames, valid, spec) if auto else spec.launch_frame
    if not 2 <= launch < n:
        raise ConfigError(f"launch_frame {launch}: needs at least 2 frames before it for the "
                          f"background and must be below the {n} frames")
    seg = Segmenter(frames[:launch], valid, spec.segment)
    run = sim_seg = None
    if run_dir is not None:
        run = render_as_footage(run_dir, spec, shape, launch, n, arch)
        sim_seg = Segmenter(run.background, valid, spec.segment, track=False)
    sim = run.frames if run is not None else {}

    picks = sorted(sim) or list(range(launch, n))
    picks = {picks[int(i)] for i in np.linspace(0, len(picks) - 1, min(MONTAGE_FRAMES, len(picks)))}
    rows, tiles = [], []
    with Display("frames", n - launch, quiet=quiet) as bar:
        for j in range(launch, n):
            cut = seg.segment(frames[j], j)
            row = dict(t=(j - launch) / spec.frame_rate_hz, frame=j, **measure(cut, spec))
            if run is not None:
                row.update({c: np.nan for c in SIM_COLUMNS})
            outlines = [(cut.mask, (255, 255, 0))]
            if j in sim:
                sim_cut = sim_seg.segment(sim[j], j, exclude=cut.excluded, mask_px=cut.mask_px)
                row.update(against_run(cut, sim_cut, run, j, valid, spec))
                outlines.append((sim_cut.mask, (255, 0, 255)))
            rows.append(row)
            if j in picks:
                tiles.append(_tile(cut.resid, outlines, row["t"]))
            bar.advance()

    made = not out.exists()
    names = COLUMNS + (SIM_COLUMNS if run is not None else ())
    claim = open_first(out / "compare.csv", newline="", encoding="utf-8")  # another's: one line
    try:
        with claim as fh:
            w = csv.writer(fh)
            w.writerow(names)
            w.writerows([[r["frame"] if k == "frame" else f"{r[k]:.6g}" for k in names] for r in rows])
        plot_extents(rows, out / "extents.png", run is not None)
        cv2.imwrite(str(out / "montage.png"), montage(tiles, run is not None))
        (out / "report.md").write_text(_report(rows, spec, seg, launch, auto, footage, run_dir),
                                       encoding="utf-8")
    except BaseException:  # stopped or failed while writing: no part of a comparison is left
        for name in OUTPUTS:
            (out / name).unlink(missing_ok=True)
        if made:
            out.rmdir()
        raise
    return out
