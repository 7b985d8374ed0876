"""Host-side tests of the subject of tests/integration/test_compare.py."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from compare_common import (
    LAUNCH,
    H,
    W,
    write_camera,
)

from taichi_chaff.cli import main
from taichi_chaff.footage import readers
from taichi_chaff.footage.compare import find_launch
from taichi_chaff.footage.readers import load_camera, read_footage, valid_region
from taichi_chaff.footage.segment import Segment, Segmenter


def test_launch_detected(footage, tmp_path):
    spec = load_camera(write_camera(tmp_path / "cam.yaml"))
    frames = read_footage(footage / "clip.avi")
    assert find_launch(frames, valid_region(spec, frames.shape[1:]), spec) == LAUNCH


def test_intensity_needs_the_gain(footage, tmp_path, capsys):
    cam = write_camera(tmp_path / "cam.yaml")
    assert main(["compare", str(footage / "png"), "--camera", str(cam), "--intensity",
                 "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "gain_counts_per_w_m2_sr" in err[0]
    assert not (tmp_path / "o").exists()


def test_noise_sigma_from_ten_background_frames():
    rng = np.random.default_rng(4)
    scene = rng.uniform(1000.0, 2000.0, (200, 240))  # a fixed pattern the median keeps
    pre = scene + rng.normal(0.0, 12.0, (10, 200, 240))
    seg = Segmenter(pre, np.ones(scene.shape, bool), Segment())
    assert seg.sigma == pytest.approx(12.0, rel=0.02)
    resid = np.stack([seg.filter(scene + rng.normal(0.0, 12.0, scene.shape) - seg.background)
                      for _ in range(4)])
    assert seg.sigma_f == pytest.approx(resid.std(), rel=0.05)  # the filtered residual's noise


def _bad(tmp_path, capsys, footage, cam):
    out = tmp_path / "out"
    assert main(["compare", str(footage), "--camera", str(cam), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("taichi-chaff: error:") and "\n" not in err
    assert not out.exists()
    return err


def test_bad_input_is_a_one_line_error_and_writes_nothing(footage, tmp_path, capsys):
    cam = write_camera(tmp_path / "cam.yaml")
    (tmp_path / "garbage.avi").write_bytes(b"not a video" * 100)
    assert "cannot read" in _bad(tmp_path, capsys, tmp_path / "garbage.avi", cam)
    (tmp_path / "empty").mkdir()
    assert "no PNG or TIFF" in _bad(tmp_path, capsys, tmp_path / "empty", cam)
    (tmp_path / "mixed").mkdir()
    cv2.imwrite(str(tmp_path / "mixed" / "a.png"), np.zeros((10, 12), np.uint16))
    cv2.imwrite(str(tmp_path / "mixed" / "b.png"), np.zeros((10, 14), np.uint16))
    assert "differ in size" in _bad(tmp_path, capsys, tmp_path / "mixed", cam)
    noise = np.random.default_rng(2).normal(100.0, 2.0, (12, 40, 50))
    np.save(tmp_path / "noise.npy", noise)
    assert "no launch found" in _bad(tmp_path, capsys, tmp_path / "noise.npy", cam)
    cv2.imwrite(str(tmp_path / "mask.png"), np.zeros((H + 1, W), np.uint8))
    masked = write_camera(tmp_path / "masked.yaml", mask="mask.png")
    assert "differs from the frames" in _bad(tmp_path, capsys, footage / "stack.npy", masked)
    cv2.imwrite(str(tmp_path / "all.png"), np.full((H, W), 255, np.uint8))
    everything = write_camera(tmp_path / "all.yaml", mask="all.png")
    assert "excludes every pixel" in _bad(tmp_path, capsys, footage / "stack.npy", everything)
    (tmp_path / "empty.png").write_bytes(b"")
    empty = write_camera(tmp_path / "empty.yaml", mask="empty.png")
    assert "cannot read the image" in _bad(tmp_path, capsys, footage / "stack.npy", empty)
    typo = write_camera(tmp_path / "typo.yaml", frame_rate=50)
    assert "frame_rate: unknown key" in _bad(tmp_path, capsys, footage / "stack.npy", typo)
    assert main(["compare", str(footage / "stack.npy"), "--camera", str(cam), "--run",
                 str(tmp_path / "nope"), "-o", str(tmp_path / "out")]) == 2
    assert "--run" in capsys.readouterr().err and not (tmp_path / "out").exists()
    old_key = write_camera(tmp_path / "old.yaml", segment=dict(open_px=1))
    assert "open_px: unknown key" in _bad(tmp_path, capsys, footage / "stack.npy", old_key)


def test_a_deep_stream_decoded_to_8_bits_is_an_error(footage, tmp_path, capsys, monkeypatch):
    """A stream of more than 8 bits that OpenCV decodes only to 8 bits (here the MJPG clip,
    its tag made to read 10 bits) cannot be read exactly: an error, not a warning."""
    monkeypatch.setattr(readers, "stream_bits", lambda cap: 10)
    err = _bad(tmp_path, capsys, footage / "clip.avi", write_camera(tmp_path / "cam.yaml"))
    assert "10-bit samples" in err and "cannot be read exactly" in err and "warning" not in err
