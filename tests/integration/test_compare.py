"""`taichi-chaff compare`: extents recovered from degraded synthetic footage (a dense
cloud, a sparse scatter of point-like foils, 8- and 16-bit videos), the round trip
through the project's own sled imagers, a run compared with its own rendering, and
every bad input an exit-2 one-liner."""

from __future__ import annotations

import csv

import cv2
import numpy as np
import pytest
import yaml
from compare_common import (
    FPS,
    LAUNCH,
    ROUND_TRIP_FROM_S,
    N,
    check_round_trip,
    clean_frames,
    degrade,
    semi_axes,
    write_camera,
)
from footage_gen import write_ffv1

from taichi_chaff.cli import main
from taichi_chaff.driver.runner import run
from taichi_chaff.footage.compare import render_as_footage
from taichi_chaff.footage.positions import weighted_span
from taichi_chaff.footage.readers import load_camera, read_footage

from helpers import taken_after_check

M_PER_PX = 0.15  # 500 m x 15 um / 50 mm


def read_csv(path):
    with open(path, newline="") as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


@pytest.mark.parametrize("source", ["png", "stack.npy", "clip.avi"])
def test_extents_recovered_from_degraded_footage(footage, tmp_path, source):
    cam = write_camera(tmp_path / "cam.yaml")
    assert main(["compare", str(footage / source), "--camera", str(cam), "-o", str(tmp_path / "o")]) == 0
    rows = read_csv(tmp_path / "o" / "compare.csv")
    assert len(rows) == N - LAUNCH and rows[0]["frame"] == LAUNCH and rows[1]["t"] == 1 / FPS
    for row in rows[10:]:  # once the carrier has left the cloud
        a, b = semi_axes(int(row["frame"]) - LAUNCH)
        for got, true in ((row["x_len"], 2 * a * M_PER_PX), (row["y_len"], 2 * b * M_PER_PX)):
            assert abs(got - true) <= max(0.05 * true, M_PER_PX), (row["frame"], got, true)
        assert abs(row["x_c"]) <= M_PER_PX and row["y_c"] > 0  # centred, drifting up
    assert {p.name for p in (tmp_path / "o").iterdir()} == \
        {"compare.csv", "extents.png", "montage.png", "report.md"}
    assert "tracked from 8 px/frame before launch, excluded; lost in 0 frames" in \
        (tmp_path / "o" / "report.md").read_text()
    assert all(r["carrier_tracked"] == 1 for r in rows)


def test_run_compared_with_its_own_rendering(tmp_path):
    over = ["chaff.count=300", "time.duration_s=0.1", "time.output_interval_s=0.01",
            "aero.enabled=false", "carrier.mach=0.005", "launcher.speed_m_s=2",
            "launcher.speed_dispersion_m_s=4", "cameras=[]"]
    run(None, out_dir=tmp_path / "run", overrides=over, plots=False)
    cam = tmp_path / "cam.yaml"
    cam.write_text(yaml.safe_dump(dict(range_m=10.0, focal_length_m=0.0125, pixel_pitch_m=15e-6,
                                       frame_rate_hz=100.0, launch_frame=4, launch_px=[40, 170],
                                       gain_counts_per_w_m2_sr=1.0, offset_counts=1000.0,
                                       segment=dict(carrier="none"))))  # gain 1: no saturation
    rendered = render_as_footage(tmp_path / "run", load_camera(cam), (200, 160), 4, 15)
    stack = np.concatenate([rendered.background, np.stack([rendered.frames[j] for j in range(4, 15)])])
    noisy = stack + np.random.default_rng(1).normal(0.0, 1.0, stack.shape)  # extra noise
    np.save(tmp_path / "footage.npy", noisy.astype(np.float32))
    args = ["compare", str(tmp_path / "footage.npy"), "--camera", str(cam), "--run",
            str(tmp_path / "run"), "-o", str(tmp_path / "o")]
    assert main(args) == 0
    rows = read_csv(tmp_path / "o" / "compare.csv")
    late = rows[4:]  # the chaffs burn from about 0.02 s
    assert len(rows) == 11 and all(np.isfinite(r["iou"]) for r in late)
    assert min(r["iou"] for r in late) > 0.8 and min(r["ncc"] for r in late) > 0.95
    for r in late:
        assert r["sim_x_len"] == pytest.approx(r["x_len"], rel=0.05, abs=0.012)
        assert r["sim_y_len"] == pytest.approx(r["y_len"], rel=0.05, abs=0.012)
    assert rows[-1]["y_len"] > 0.3  # spread at 4 m/s for 0.1 s
    assert "mean IoU" in (tmp_path / "o" / "report.md").read_text()
    # The footage's radiant intensity from counts against the run's from its foils.
    for r in late:
        assert r["intensity_w_sr"] == pytest.approx(r["pos_intensity_w_sr"], rel=0.05)
    assert "radiant intensity" in (tmp_path / "o" / "report.md").read_text()


# Sparse footage: 1000 point-like foils at 0.3 m per pixel (500 m, 25 mm, 15 um), PSF
# and noise, a fast carrier with its plume, the cloud growing to 80 x 50 m.
SPARSE = dict(range_m=500.0, focal_length_m=0.025, pixel_pitch_m=15e-6, frame_rate_hz=50.0)


SW, SH, SN, SLAUNCH, SPX = 400, 300, 30, 6, 0.3


S_ORIGIN = (120.0, 190.0)  # launch point (u, v)


def sparse_footage(seed: int = 3) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    """uint16 frames and, per frame, the foils' (u, v) and fluxes (counts): uniform in an
    ellipse that grows linearly to 80 x 50 m and drifts behind a carrier that flies at
    15 px/frame; bilinear splats through a Gaussian PSF (sigma 0.7 px), noise 12 counts."""
    rng = np.random.default_rng(seed)
    r, phi = np.sqrt(rng.uniform(0, 1, 1000)), rng.uniform(0, 2 * np.pi, 1000)
    unit = np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)
    flux = rng.uniform(400.0, 3000.0, 1000)
    bg = 3000.0 + np.linspace(0.0, 300.0, SH)[:, None] + np.zeros((1, SW))
    frames, foils = [], []
    for j in range(SN):
        k = j - SLAUNCH
        img = np.zeros((SH, SW))
        uv = np.zeros((0, 2))
        if k > 0:
            grow = k / (SN - 1 - SLAUNCH)
            semi = np.array([40.0, 25.0]) / SPX * grow
            uv = np.array(S_ORIGIN) + [2.0 * k, -3.0 * k] + unit * semi * [1, -1]
            i0 = np.floor(uv - 0.5).astype(int)
            f = uv - 0.5 - i0
            for du, dv, w in ((0, 0, (1 - f[:, 0]) * (1 - f[:, 1])), (1, 0, f[:, 0] * (1 - f[:, 1])),
                              (0, 1, (1 - f[:, 0]) * f[:, 1]), (1, 1, f[:, 0] * f[:, 1])):
                np.add.at(img, (i0[:, 1] + dv, i0[:, 0] + du), w * flux)
        u = int(S_ORIGIN[0] + 15 * k)
        cv2.ellipse(img, (u - 14, int(S_ORIGIN[1])), (14, 3), 0, 0, 360, 1500.0, -1)  # plume
        cv2.circle(img, (u, int(S_ORIGIN[1])), 4, 20000.0, -1)
        img = cv2.GaussianBlur(img, (0, 0), 0.7)
        frames.append(np.clip(bg + img + rng.normal(0.0, 12.0, img.shape), 0, 65535))
        foils.append((uv, flux))
    return np.stack(frames).astype(np.uint16), foils


def test_sparse_cloud_of_point_like_foils(tmp_path):
    frames, foils = sparse_footage()
    np.save(tmp_path / "sparse.npy", frames)
    cam = tmp_path / "cam.yaml"
    cam.write_text(yaml.safe_dump(dict(SPARSE, launch_px=list(S_ORIGIN))))
    args = ["compare", str(tmp_path / "sparse.npy"), "--camera", str(cam), "-o", str(tmp_path / "o")]
    assert main(args) == 0
    rows = read_csv(tmp_path / "o" / "compare.csv")
    assert rows[0]["frame"] == SLAUNCH + 1  # the first frame with foils
    errors = []
    for row in rows[6:]:  # the carrier and its plume clear of the cloud
        uv, flux = foils[int(row["frame"])]
        for name, s in (("x", uv[:, 0] * SPX), ("y", -uv[:, 1] * SPX)):
            errors += [row[f"{name}_len"] / np.ptp(s) - 1,
                       row[f"{name}_span_1_99"] / weighted_span(s, flux) - 1]
    errors = np.abs(np.reshape(errors, (-1, 4)))
    assert np.all(np.median(errors, axis=0) < 0.05), np.median(errors, axis=0)
    assert rows[-1]["x_len"] > 70 and rows[-1]["detections"] > 300
    assert "tracked from 15 px/frame" in (tmp_path / "o" / "report.md").read_text()


def ffv1(path, frames: np.ndarray) -> bool:
    """Write 16-bit grey FFV1, as the renderer does; False where OpenCV's FFmpeg lacks it."""
    return write_ffv1(path, frames, FPS)


def test_16_bit_video_is_read_exactly(tmp_path, capsys):
    faint = degrade(3000.0 + (clean_frames() - 3000.0) / 20.0)  # a 200-count cloud: 13 sigma
    if not ffv1(tmp_path / "counts.mkv", faint):
        pytest.skip("OpenCV's FFmpeg has no FFV1 encoder here")
    assert np.array_equal(read_footage(tmp_path / "counts.mkv"), faint)
    np.save(tmp_path / "counts.npy", faint)
    cam = write_camera(tmp_path / "cam.yaml")
    for name in ("counts.mkv", "counts.npy"):
        out = str(tmp_path / name[-3:])
        assert main(["compare", str(tmp_path / name), "--camera", str(cam), "-o", out]) == 0
    assert "warning" not in capsys.readouterr().err
    assert (tmp_path / "mkv" / "compare.csv").read_text() == (tmp_path / "npy" / "compare.csv").read_text()
    rows = read_csv(tmp_path / "mkv" / "compare.csv")
    a, b = semi_axes(N - 1 - LAUNCH)
    assert rows[0]["frame"] == LAUNCH and rows[-1]["x_len"] == pytest.approx(2 * a * M_PER_PX, rel=0.05)


def test_8_bit_video_warns_in_one_line(footage, tmp_path, capsys):
    cam = write_camera(tmp_path / "cam.yaml")
    assert main(["compare", str(footage / "clip.avi"), "--camera", str(cam), "-o", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err.strip()
    assert err.startswith("taichi-chaff: warning:") and "8-bit video" in err and "\n" not in err


def test_round_trip_through_the_sled_imagers(tmp_path):
    over = ["chaff.count=300", "time.duration_s=0.3", "time.output_interval_s=0.05", "time.dt_s=2e-4",
            "interference.enabled=false"]
    run(None, out_dir=tmp_path / "run", overrides=over, plots=False)
    check_round_trip(tmp_path / "run", tmp_path)
    # --run on the sparse cloud: the run against imager_2's frames of itself, through the
    # camera file written with them and nothing else
    frames = tmp_path / "run" / "frames" / "imager_2"
    args = ["compare", str(frames), "--camera", str(frames / "camera.yaml"), "--run",
            str(tmp_path / "run"), "-o", str(tmp_path / "against")]
    assert main(args) == 0
    rows = [r for r in read_csv(tmp_path / "against" / "compare.csv") if r["t"] >= ROUND_TRIP_FROM_S]
    assert np.median([r["iou"] for r in rows]) > 0.9 and min(r["ncc_density"] for r in rows) > 0.95
    assert min(r["ncc"] for r in rows) > 0.95
    for k in ("x_len", "y_len", "x_span_1_99", "y_span_1_99"):
        assert np.median([abs(r[f"sim_{k}"] / r[k] - 1) for r in rows]) < 0.02, k
        assert np.median([abs(r[f"sim_{k}"] / r[f"pos_{k}"] - 1) for r in rows]) < 0.05, k
    assert "ncc_density" in (tmp_path / "against" / "compare.csv").read_text().splitlines()[0]


@pytest.mark.parametrize("stop", [KeyboardInterrupt, OSError])
def test_a_stop_while_writing_leaves_no_part_of_the_comparison(footage, tmp_path, monkeypatch, stop):
    """A stop signal (KeyboardInterrupt) or a failure after compare.csv is written, while
    the figures are drawn: the output directory, new before, is gone."""
    import taichi_chaff.footage.compare as cmp_mod

    def fail(*args):
        assert (tmp_path / "o" / "compare.csv").exists()
        raise stop

    monkeypatch.setattr(cmp_mod, "plot_extents", fail)
    with pytest.raises(stop):
        cmp_mod.compare(footage / "stack.npy", write_camera(tmp_path / "cam.yaml"), out=tmp_path / "o")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cam.yaml"]


def test_output_taken_meanwhile_is_one_line_and_leaves_theirs(footage, tmp_path, capsys, monkeypatch):
    """Another process writes the checked -o before this compare does: one line, exit 2,
    and its compare.csv left as it is."""
    import taichi_chaff.footage.compare as cmp_mod

    out = tmp_path / "o"
    taken_after_check(monkeypatch, cmp_mod, out / "compare.csv")
    cam = write_camera(tmp_path / "cam.yaml")
    assert main(["compare", str(footage / "stack.npy"), "--camera", str(cam), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "holds the files of another run or process" in err
    assert [p.name for p in out.iterdir()] == ["compare.csv"]
    assert (out / "compare.csv").read_text() == "theirs"
