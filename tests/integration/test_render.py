"""Thermal-imager renderer: radiometric sums, geometry, determinism, errors, run I/O."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap

import cv2
import h5py
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from taichi_chaff.cli import main
from taichi_chaff.driver.rerender import render_run
from taichi_chaff.driver.runner import run
from taichi_chaff.render import radiometry as rad
from taichi_chaff.render.renderer import Renderer, camera_basis
from taichi_chaff.scenario.load import load_scenario

A, B = 0.025, 0.030  # chaff sides, m


PITCH, FOCAL = 15e-6, 0.05


# A black sky, no atmosphere, every chaff a 900 K blackbody from t = 0.
CLEAN = ["ground.enabled=false", "scene.sky={radiance_w_m2_sr: 0.0}", "scene.extinction_per_km=0",
         "scene.path_radiance=none",
         "burn={ignition_delay_s: 0, ignition_delay_sd_s: 0, rise_s: 0, rise_sd_s: 0, "
         "plateau_temperature_k: 900, plateau_temperature_sd_k: 0, plateau_s: 100, "
         "plateau_sd_s: 0, emissivity: 1.0, emissivity_sd: 0}"]


PROBE = ("{name: %s, position_m: [0, 0, 0], look_at_m: [0, 0, 1], resolution: [256, 200], "
         "detector: {netd_k: 0}, %s}")


FACE_ON = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # nd = +z, to the camera


def about(axis: str, deg: float) -> np.ndarray:
    return Rotation.from_euler(axis, deg, degrees=True).as_matrix()


@pytest.fixture(scope="module")
def probe():
    """One chaff and three cameras at the origin looking along +z: no PSF, a wide
    Gaussian PSF and an f/8 Airy PSF."""
    cams = ", ".join([PROBE % ("bare", "psf: none"), PROBE % ("blur", "psf_sigma_px: 1.5"),
                      PROBE % ("airy", "psf: airy, f_number: 8")])
    return Renderer(load_scenario(None, ["chaff.count=1", f"cameras=[{cams}]", *CLEAN]))


def signal(r: Renderer, rng_m: float, triad=FACE_ON, cam: int = 0, offset_px=(0.37, 0.21)):
    """Summed excess radiance x pixel area of one chaff at range rng_m (pixels^2 W m^-2 sr^-1)."""
    lateral = np.array([*offset_px, 0.0]) * rng_m * PITCH / FOCAL
    r.frames(np.array([[0.0, 0.0, rng_m]]) + lateral, triad[None], 1.0, [cam])
    return r.excess_image(cam).sum()


@pytest.mark.parametrize("rng_m", [500.0, 50.0, 2.0])  # sub-pixel, about 2 px, 40 px across
def test_face_on_power_is_intensity_times_solid_angle(probe, rng_m):
    radiance = rad.inband_radiance(900.0, (3.7, 4.8))
    intensity = radiance * A * B  # W/sr, both faces emit, face-on
    assert intensity == pytest.approx(1.68, rel=2e-3)  # 7.5 cm^2 at 900 K (docs/rendering.md)
    aperture = np.pi * (FOCAL / (2 * 2.0)) ** 2  # f/2
    pixel_sr = (PITCH / FOCAL) ** 2
    power = signal(probe, rng_m) * pixel_sr * aperture  # W at the aperture
    assert power == pytest.approx(intensity * aperture / rng_m**2, rel=0.01)


@pytest.mark.parametrize("rng_m", [500.0, 2.0])
def test_edge_on_is_dark(probe, rng_m):
    face = signal(probe, rng_m, offset_px=(0.0, 0.0))  # on the axis: the line of sight is z
    for edge in (about("x", 90) @ FACE_ON, about("y", 90) @ FACE_ON):
        assert abs(signal(probe, rng_m, edge, offset_px=(0.0, 0.0))) < 1e-6 * face


@pytest.mark.parametrize("rng_m", [300.0, 3.0])
def test_doubling_the_range_quarters_the_signal(probe, rng_m):
    assert signal(probe, 2 * rng_m) / signal(probe, rng_m) == pytest.approx(0.25, rel=1e-4)


@pytest.mark.parametrize("rng_m", [500.0, 5.0, 2.0])
def test_rotation_about_the_view_axis_keeps_the_sum(probe, rng_m):
    sums = [signal(probe, rng_m, about("z", deg) @ FACE_ON) for deg in (0, 17, 45, 73, 130)]
    np.testing.assert_allclose(sums, sums[0], rtol=1e-7)


@pytest.mark.parametrize("rng_m", [500.0, 2.0])
def test_psf_keeps_the_energy(probe, rng_m):
    bare = signal(probe, rng_m, cam=0)
    assert signal(probe, rng_m, cam=1) == pytest.approx(bare, rel=1e-9)
    assert signal(probe, rng_m, cam=2) == pytest.approx(bare, rel=1e-9)


@pytest.mark.gpu
def test_occlusion_hides_the_chaff_behind(ti_arch):
    cam = PROBE.replace("[256, 200]", "[128, 96]") % ("c", "psf: none")
    base = ["chaff.count=2", f"cameras=[{cam}]", *CLEAN]
    pos = np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 3.0]])  # the far one exactly behind
    triad = np.stack([FACE_ON, FACE_ON])
    sums = {}
    for occlude in (False, True):
        r = Renderer(load_scenario(None, base + [f"scene.occlusion={str(occlude).lower()}"]), ti_arch)
        r.frames(pos, triad, 1.0)
        sums[occlude] = r.excess_image(0).sum()
    near = rad.inband_radiance(900.0, (3.7, 4.8)) * A * B / 4.0 * (FOCAL / PITCH) ** 2
    assert sums[True] == pytest.approx(near, rel=1e-6)
    assert sums[False] == pytest.approx(near * (1 + 4.0 / 9.0), rel=1e-6)


def test_cloud_extent_in_the_frame_matches_the_projection():
    rng = np.random.default_rng(5)
    n = 300
    pos = rng.uniform([-4.0, 7.5, -1.5], [4.0, 12.5, 1.5], (n, 3))
    triad = np.stack([about("z", d) @ FACE_ON for d in rng.uniform(0, 360, n)])
    eye = np.array([0.0, 10.0, 200.0])
    sc = load_scenario(None, [f"chaff.count={n}", "ground.enabled=false",
                              "cameras=[{name: c, position_m: [0, 10, 200], look_at_m: [0, 10, 0]}]",
                              "burn.plateau_temperature_sd_k=0", "burn.ignition_delay_sd_s=0"])
    r = Renderer(sc)
    counts = r.frames(pos, triad, 0.5)[0]
    rows, cols = np.nonzero(counts > r.floor_counts(0) + 30)  # threshold above background
    # geometric extent: every corner pos +- a/2 nl +- b/2 nh through the pinhole
    fwd, right, down = np.array([0, 0, -1.0]), np.array([1.0, 0, 0]), np.array([0, -1.0, 0])
    np.testing.assert_allclose(np.stack(camera_basis(sc.cameras[0])), [fwd, right, down], atol=1e-15)
    nl, nh = triad[:, :, 0], triad[:, :, 2]
    d = np.concatenate([pos + 0.5 * (sa * A * nl + sb * B * nh)
                        for sa, sb in ((1, 1), (-1, 1), (-1, -1), (1, -1))]) - eye
    f_px = FOCAL / PITCH
    u = 320 + f_px * (d @ right) / (d @ fwd)
    v = 256 + f_px * (d @ down) / (d @ fwd)
    tol = 1 + rad.psf_kernel(sc.cameras[0]).shape[0] // 2  # one pixel plus the PSF radius
    assert abs(cols.min() - u.min()) <= tol and abs(cols.max() + 1 - u.max()) <= tol
    assert abs(rows.min() - v.min()) <= tol and abs(rows.max() + 1 - v.max()) <= tol
    assert (u.max() - u.min()) > 100  # the cloud spans many pixels


THREADS_SCRIPT = textwrap.dedent("""
    import hashlib, sys
    import numpy as np
    from scipy.spatial.transform import Rotation
    from taichi_chaff.scenario.load import load_scenario
    from taichi_chaff.render.renderer import Renderer
    n = 3000
    rng = np.random.default_rng(2)
    pos = np.vstack([rng.normal([0, 20, 0], 5, (n - 40, 3)), rng.normal([0, 20, 480], 0.3, (40, 3))])
    triad = Rotation.random(n, random_state=3).as_matrix()
    cams = "[{name: a, psf: airy}, {name: b, position_m: [0, 20, 483], look_at_m: [0, 20, 0]}]"
    sc = load_scenario(None, [f"chaff.count={n}", f"cameras={cams}"])
    r = Renderer(sc, threads=int(sys.argv[1]))
    h = hashlib.sha256()
    for t in (0.1, 0.5):
        for i, counts in r.frames(pos, triad, t).items():
            h.update(counts.tobytes())
            h.update(r.excess_image(i).tobytes())
    print(h.hexdigest())
""")


def test_identical_frames_at_one_and_two_threads():
    procs = [subprocess.Popen([sys.executable, "-c", THREADS_SCRIPT, str(k)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for k in (1, 2)]
    out = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-2000:] for o in out]
    digests = [o[0].split()[-1] for o in out]
    assert digests[0] == digests[1]


def _files(root):
    return {p.relative_to(root).as_posix(): p.read_bytes()
            for p in root.rglob("*") if p.is_file() and p.suffix in (".png", ".csv")}


def test_render_after_run_equals_render_during_run(tmp_path):
    cams = ("[{name: a, position_m: [-1, 1.5, 30], look_at_m: [4, 1.5, 0], resolution: [160, 128], "
            "focal_length_m: 0.025, lead_in_s: 0.05, output: {preview_every: 5}}, "
            "{name: b, position_m: [1, 3, 20], look_at_m: [4, 1.5, 0], resolution: [96, 64], "
            "frame_rate_hz: 50, start_s: 0.02, psf: airy, "
            "detector: {fixed_pattern: {offset_rms_counts: 2.0}}, output: {colormap: ironbow}}]")
    over = ["chaff.count=64", "time.duration_s=0.1", "aero.enabled=false", f"cameras={cams}"]
    res = run(None, out_dir=tmp_path / "run", overrides=over, plots=False)
    run_dir = tmp_path / "run"
    assert len(res.times) == 3  # extents at the output times (every 0.05 s)
    with h5py.File(run_dir / "snapshots.h5", "r") as f:  # snapshots also at frame times
        assert len(f["t"]) == 11
    index = (run_dir / "frames" / "a" / "frames.csv").read_text().splitlines()
    assert index[0] == "frame,t,file,max,sum" and len(index) == 1 + 5 + 11  # 5 frames before launch
    times = [float(row.split(",")[1]) for row in index[1:]]
    assert np.allclose(times, np.arange(-5, 11) / 100.0)
    assert index[6].startswith("5,0.0,frame_000005.png")  # the launch
    # b: 0.1 s of lead-in before its start at 0.02 s: 4 frames before launch, then 0 to 0.1 s
    b_index = (run_dir / "frames" / "b" / "frames.csv").read_text().splitlines()
    assert [float(row.split(",")[1]) for row in b_index[1:]] == pytest.approx(np.arange(-4, 6) / 50.0)
    assert sorted(p.name for p in (run_dir / "frames" / "a" / "preview").iterdir()) == \
        ["frame_000000.png", "frame_000005.png", "frame_000010.png", "frame_000015.png"]
    first = cv2.imread(str(run_dir / "frames" / "a" / "frame_000012.png"), cv2.IMREAD_UNCHANGED)
    assert first.dtype == np.uint16 and first.shape == (128, 160)
    assert (run_dir / "frames" / "a" / "preview.mp4").stat().st_size > 0
    mkv = run_dir / "frames" / "a" / "counts.mkv"
    if mkv.exists():  # lossless 16-bit video where OpenCV's FFmpeg has FFV1
        cap = cv2.VideoCapture(str(mkv), cv2.CAP_FFMPEG, [cv2.CAP_PROP_CONVERT_RGB, 0])
        frames = []
        while (got := cap.read())[0]:
            frames.append(got[1])
        assert len(frames) == 16 and np.array_equal(frames[12], first)

    assert render_run(run_dir, out_dir=tmp_path / "again") == 16 + 10
    during, after = _files(run_dir / "frames"), _files(tmp_path / "again" / "frames")
    assert during.keys() == after.keys() and len(during) == (16 + 4 + 1) + (10 + 1 + 1)
    assert all(during[k] == after[k] for k in during)

    assert main(["render", str(run_dir), "--camera", "b"]) == 0  # in place, one camera
    assert _files(run_dir / "frames") == during
    assert main(["render", str(run_dir), "--camera", "nope"]) == 2


CARRIER_CAM = ("cameras=[{position_m: [0, 1.5, 500], look_at_m: [0, 1.5, 0], resolution: [320, 64], "
               "psf: none, detector: {netd_k: 0, gain_counts_per_w_m2_sr: 1}}]")


def test_carrier_signal_is_its_quads_radiance_times_area_and_it_moves_with_the_carrier():
    sc = load_scenario(None, ["chaff.count=1", "carrier.speed_m_s=200", "carrier.mach=null",
                              "carrier.signature={enabled: true, body_temperature_k: 400, "
                              "plume_segments: 4}", CARRIER_CAM, *CLEAN])
    sig, r = sc.carrier.signature, Renderer(sc)
    pos, triad = np.array([[0.0, 1.5, 0.0]]), FACE_ON[None]
    px2_per_m2 = (FOCAL / (PITCH * 500.0)) ** 2  # pixels per m^2 at the carrier's range
    band = (3.7, 4.8)
    s = (np.arange(4) + 0.5) / 4 * sig.plume_length_m
    width = sig.plume_diameter_m * (1 + (sig.plume_spread - 1) * s / sig.plume_length_m)
    temp = 288.15 + (sig.plume_temperature_k - 288.15) * np.exp(-s / sig.plume_decay_m)
    plume = sig.plume_emissivity * rad.inband_radiance(temp, band) * width * sig.plume_length_m / 4
    body = sig.body_emissivity * rad.inband_radiance(400.0, band) * sig.body_length_m * sig.body_diameter_m
    centres = []
    for t in (-0.05, -0.04, 0.02):  # foils in the launcher before launch; the carrier moves on
        r.frames(pos, triad, t)
        img = r.excess_image(0)
        if t < 0:
            assert img.sum() == pytest.approx((body + plume.sum()) * px2_per_m2, rel=0.01)
        v, u = np.nonzero(img > 0.5 * img.max())  # the hot plume
        centres.append(u.mean())
    metres_per_px = 500.0 * PITCH / FOCAL
    assert (centres[1] - centres[0]) * metres_per_px == pytest.approx(200 * 0.01, rel=0.02)
    assert (centres[2] - centres[0]) * metres_per_px == pytest.approx(200 * 0.07, rel=0.02)
    off = load_scenario(sc, ["carrier.signature.enabled=false"])
    r_off = Renderer(off)
    r_off.frames(pos, triad, -0.05)
    assert r_off.excess_image(0).sum() == 0.0


@pytest.fixture(scope="module")
def camera_run(tmp_path_factory):
    """A tiny run with one small camera: 11 frames of 64 x 48."""
    run_dir = tmp_path_factory.mktemp("cam") / "run"
    cams = ("[{name: a, position_m: [-1, 1.5, 30], look_at_m: [4, 1.5, 0], resolution: [64, 48], "
            "focal_length_m: 0.025, output: {preview_every: 5}}]")
    run(None, out_dir=run_dir, plots=False,
        overrides=["chaff.count=32", "time.duration_s=0.1", "aero.enabled=false", f"cameras={cams}"])
    return run_dir


@pytest.mark.parametrize("damage", ["truncate", "garbage"])
def test_render_of_a_damaged_snapshot_file_leaves_the_frames(capsys, tmp_path, camera_run, damage):
    """A truncated or unreadable snapshots.h5: one line naming it, exit 2, and every old
    frame, preview and index byte for byte as before, no temporary folder left."""
    from helpers import run_cli

    run_dir = tmp_path / "run"
    shutil.copytree(camera_run, run_dir)
    before = _files(run_dir / "frames")
    h5 = run_dir / "snapshots.h5"
    data = h5.read_bytes()
    h5.write_bytes(data[: len(data) // 2] if damage == "truncate" else b"not hdf5 " * 100)
    rc, out, err = run_cli(capsys, ["render", str(run_dir)])
    assert rc == 2 and "Traceback" not in err
    assert len(err.splitlines()) == 1 and str(h5) in err, err
    assert _files(run_dir / "frames") == before
    assert sum(k.startswith("a/frame_") for k in before) == 10 + 11  # the 0.1 s lead-in, 0-0.1 s
    assert sorted(p.name for p in run_dir.iterdir() if p.name.startswith(".")) == []


def test_render_failing_midway_leaves_the_frames(tmp_path, camera_run, monkeypatch):
    """A failure while frames are written (here: the sixth frame's render) keeps the old
    frames and removes the half-written new ones."""
    from taichi_chaff.render import renderer as rmod

    run_dir = tmp_path / "run"
    shutil.copytree(camera_run, run_dir)
    before = _files(run_dir / "frames")
    calls = []
    real = rmod.Renderer.frames

    def failing(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 6:
            raise OSError("disk full")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(rmod.Renderer, "frames", failing)
    with pytest.raises(OSError, match="disk full"):
        render_run(run_dir)
    assert _files(run_dir / "frames") == before
    assert [p.name for p in run_dir.iterdir() if p.name.startswith(".")] == []
