"""SIGTERM and SIGHUP stop a command as Ctrl-C does: the same message, the outputs of
the times done so far complete (``provenance.json`` says ``interrupted``), a stopped
member left for the resume, old frames kept; exit code 128 + the signal's number.

Each test starts the command in a subprocess, waits until it has made progress (a
file appears), sends the signal to that process alone and reads what it left."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from taichi_chaff.driver.runner import run

SIGNALS = [pytest.param(signal.SIGTERM, 143, id="SIGTERM"),
           pytest.param(signal.SIGHUP, 129, id="SIGHUP")]


QUICK = ["chaff.count=40", "interference.enabled=false", "ground.enabled=false", "cameras=[]"]


LONG = QUICK + ["time.duration_s=60"]  # far longer than any test waits


UNCERTAIN = "uncertainty=[{key: aero.cx0, dist: uniform, low: 0.01, high: 0.02}]"


def sets(overrides):
    return [a for o in overrides for a in ("--set", o)]


def stop_when(args, cwd: Path, ready, signum, timeout=120, heartbeat_s=3600.0,
              group=False) -> tuple[int, str]:
    """``taichi-chaff ARGS`` in ``cwd``, sent ``signum`` once ``ready()`` (``group``: sent to
    its whole process group, as a batch scheduler does, and no process of the group may be
    left after it exits): exit code and stderr,
    less the first run's compile notice (tests/test_heartbeat.py) and the plain progress
    lines (every ``heartbeat_s``; stderr is a file, ``cwd/stderr.txt``, that ``ready`` may read)."""
    env = {**os.environ, "TAICHI_CHAFF_HEARTBEAT_S": str(heartbeat_s)}
    log = open(cwd / "stderr.txt", "w+")
    proc = subprocess.Popen([sys.executable, "-m", "taichi_chaff.cli", *args], cwd=cwd, env=env,
                            stdout=subprocess.DEVNULL, stderr=log, text=True, start_new_session=group,
                            preexec_fn=lambda: [signal.signal(s, signal.SIG_DFL)
                                                for s in (signal.SIGTERM, signal.SIGHUP)])
    try:
        deadline = time.monotonic() + timeout
        while proc.poll() is None and not ready() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, f"finished before the signal: {(cwd / 'stderr.txt').read_text()}"
        os.killpg(proc.pid, signum) if group else proc.send_signal(signum)
        proc.wait(timeout=60)
        if group:
            time.sleep(1.0)
            assert live_in_group(proc.pid) == [], "a worker is left"
    finally:
        if proc.poll() is None:
            proc.kill()
        log.close()
    err = (cwd / "stderr.txt").read_text()
    (cwd / "stderr.txt").unlink()
    return proc.returncode, "".join(ln for ln in err.splitlines(True)
                                    if not ln.startswith(("compiling kernels for this machine", "frames: ")))


def live_in_group(pgid: int) -> list[int]:
    """The processes of process group ``pgid`` that still run (not zombies, which an
    init that does not reap leaves behind), from /proc."""
    live = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            live.append(int(stat.parent.name))
    return live


def lines(path: Path) -> int:
    try:
        return len(path.read_text().splitlines())
    except OSError:
        return 0


@pytest.mark.parametrize("signum, code", SIGNALS)
def test_run_stops_cleanly(tmp_path, signum, code):
    out = tmp_path / "out"
    rc, err = stop_when(["run", "-o", "out", "--no-progress", *sets(LONG)], tmp_path,
                        lambda: lines(out / "extents.csv") > 4, signum)
    assert rc == code, err
    rows = list(csv.DictReader(open(out / "extents.csv")))
    last = float(rows[-1]["t"])
    assert err == f"interrupted: out holds the times up to t = {last:.3f} s\n"
    assert 0.15 <= last < 60
    assert json.loads((out / "provenance.json").read_text())["interrupted"] is True
    assert (out / "plots" / "extents.png").stat().st_size > 0
    import h5py

    with h5py.File(out / "snapshots.h5", "r") as f:
        assert len(f["t"]) == len(rows)


@pytest.fixture(scope="module")
def camera_run(tmp_path_factory):
    """A run with one small camera at 100 Hz over 2 s: 201 frames to re-render."""
    run_dir = tmp_path_factory.mktemp("cam") / "run"
    cams = "[{name: a, position_m: [-1, 1.5, 30], look_at_m: [4, 1.5, 0], resolution: [64, 48]}]"
    run(None, out_dir=run_dir, plots=False,
        overrides=["chaff.count=16", "time.duration_s=2", "aero.enabled=false", f"cameras={cams}"])
    return run_dir


def _frames(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in root.rglob("*") if p.is_file()}


@pytest.mark.parametrize("signum, code", SIGNALS)
def test_render_stops_and_keeps_the_old_frames(tmp_path, camera_run, signum, code):
    run_dir = tmp_path / "run"
    shutil.copytree(camera_run, run_dir)
    before = _frames(run_dir / "frames")

    def rendering():
        return any(len(list(p.glob("a/frame_*.png"))) > 3 for p in run_dir.glob(".frames-*"))

    rc, err = stop_when(["render", "run"], tmp_path, rendering, signum)
    assert (rc, err) == (code, "taichi-chaff: interrupted\n")
    assert _frames(run_dir / "frames") == before and len(before) > 200
    assert [p.name for p in run_dir.iterdir() if p.name.startswith(".")] == []


def _members(out: Path) -> list[str]:
    return sorted(p.name for p in (out / "members").glob("*.csv")) if (out / "members").is_dir() else []


@pytest.mark.parametrize("signum, code", SIGNALS)
def test_serial_sweep_stops_and_resumes(tmp_path, signum, code):
    out = tmp_path / "s"
    args = ["sweep", *sets(QUICK + ["time.duration_s=0.3"]), "--vary", "aero.damping_scale=1:4:40",
            "--workers", "0", "-o", "s", "--no-progress"]
    rc, err = stop_when(args, tmp_path, lambda: len(_members(out)) >= 2, signum)
    assert (rc, err) == (code, "taichi-chaff: interrupted\n")
    done = _members(out)
    assert 2 <= len(done) < 40 and not list((out / "members").glob("*.tmp"))
    for name in done:  # each member written is whole: all 7 output times
        assert lines(out / "members" / name) == 1 + 7
    assert json.loads((out / "manifest.json").read_text())["seeds"] == 1
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["interrupted"] is True and (prov["members"], prov["members_done"]) == (40, len(done))


def test_sweep_on_local_workers_stops_with_its_process_group(tmp_path):
    out = tmp_path / "s"
    args = ["sweep", *sets(QUICK + ["time.duration_s=1"]), "--vary", "aero.damping_scale=1:4:400",
            "--workers", "2", "-o", "s", "--no-progress"]
    rc, err = stop_when(args, tmp_path, lambda: len(_members(out)) >= 2, signal.SIGTERM, group=True)
    assert (rc, err) == (143, "taichi-chaff: interrupted\n")
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["interrupted"] is True and prov["members_done"] == len(_members(out)) >= 2


@pytest.mark.parametrize("signum, code", SIGNALS)
def test_serial_predict_stops_and_resumes(tmp_path, signum, code):
    out = tmp_path / "p"
    args = ["predict", *sets(QUICK + ["time.duration_s=0.3", UNCERTAIN]), "--members", "40",
            "--workers", "0", "-o", "p", "--no-progress"]
    rc, err = stop_when(args, tmp_path, lambda: len(_members(out)) >= 2, signum)
    assert (rc, err) == (code, "taichi-chaff: interrupted\n")
    done = _members(out)
    assert 2 <= len(done) < 40
    assert all(lines(out / "members" / name) == 1 + 7 for name in done)
    assert not (out / "bands.csv").exists()
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["interrupted"] is True and prov["members_done"] == len(done)


def after(seconds: float):
    """A ``ready`` for stop_when: this many seconds from now."""
    start = time.monotonic()
    return lambda: time.monotonic() - start > seconds


@pytest.mark.parametrize("signum, code", SIGNALS)
def test_validate_stops_and_writes_no_report(tmp_path, signum, code):
    rc, err = stop_when(["-q", "validate", "--count", "3000", *sets(QUICK[1:]), "-o", "v.md"], tmp_path,
                        after(4.0), signum)
    assert (rc, err) == (code, "taichi-chaff: interrupted\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.parametrize("signum, code", SIGNALS)
def test_calibrate_stops_and_writes_no_fit(tmp_path, signum, code):
    (tmp_path / "m.csv").write_text("t,x_len,y_len\n10,1.0,0.5\n50,2.0,1.0\n")  # 50 s runs
    args = ["-q", "calibrate", *sets(LONG), "--measured", "m.csv", "--fit", "aero.cx0=0.005:0.02",
            "--seeds", "1", "--starts", "1", "-o", "c"]
    rc, err = stop_when(args, tmp_path, after(4.0), signum)
    assert (rc, err) == (code, "taichi-chaff: interrupted\n")
    assert not (tmp_path / "c" / "fitted_scenario.yaml").exists()


@pytest.mark.parametrize("signum, code", SIGNALS)
def test_compare_stops_and_writes_nothing(tmp_path, signum, code):
    """Footage of 1500 frames (footage_gen's scene, its record repeated), stopped while its
    frames are measured: the first plain progress line has come."""
    from footage_gen import Scene, footage

    scene = Scene()
    c16, _ = footage(scene)
    pre = scene.pre_frames
    np.save(tmp_path / "long.npy", np.concatenate([c16[:pre]] + [c16[pre:]] * 33))
    (tmp_path / "cam.yaml").write_text(yaml.safe_dump(dict(
        range_m=500.0, focal_length_m=0.075, pixel_pitch_m=15e-6, frame_rate_hz=scene.fps,
        launch_px=list(scene.launch_px), launch_frame=pre)))

    def measuring():
        return "frames: " in (tmp_path / "stderr.txt").read_text()

    rc, err = stop_when(["compare", "long.npy", "--camera", "cam.yaml", "-o", "cmp"], tmp_path, measuring,
                        signum, heartbeat_s=0.2)
    assert (rc, err) == (code, "taichi-chaff: interrupted\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cam.yaml", "long.npy"]
