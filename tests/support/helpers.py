"""Shared helpers of the physics and input-handling tests (imported as ``helpers``).

Everything here is independent of the package's numerics: random states, the
mirror map and the error measures are written from their definitions.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from taichi_chaff.physics.launcher import CloudState
from taichi_chaff.scenario.load import load_scenario
from taichi_chaff.scenario.schema import Scenario

GRAVITY = np.array([0.0, -9.80665, 0.0])  # ground frame, y up
P_MIRROR = np.diag([1.0, 1.0, -1.0])  # reflection z -> -z


# Wake interference between chaffs (sec. 3.2) is off in the tests of isolated-plate
# physics and of the oracle, which models isolated chaffs.
ISOLATED = ("interference.enabled=false",) if "interference" in Scenario.model_fields else ()
# No imagers: a run directory without rendered frames (quick to write).
NO_CAMERAS = ("cameras=[]",) if "cameras" in Scenario.model_fields else ()


def scenario(*overrides: str, source=None):
    """Scenario from a source (None: embedded sled default) and key.path=value strings."""
    return load_scenario(source, list(overrides))


def isolated(*overrides: str, source=None):
    """As ``scenario``, with no interference between chaffs."""
    return load_scenario(source, [*ISOLATED, *overrides])


def run_cli(capsys, args: list[str]) -> tuple[int, str, str]:
    """``taichi-chaff ARGS`` in this process: exit code (argparse's too) and the captured
    stdout and stderr."""
    from taichi_chaff import cli

    try:
        rc = cli.main(args)
    except SystemExit as exc:  # argparse: --help, --version, bad options
        rc = exc.code
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def max_rel_err(got, ref, floor: float = 0.0) -> float:
    """max |got - ref| / max(max |ref|, floor): error relative to the array's magnitude."""
    got, ref = np.asarray(got, float), np.asarray(ref, float)
    scale = max(float(np.max(np.abs(ref))), floor)
    return float(np.max(np.abs(got - ref))) / scale if scale > 0 else float(np.max(np.abs(got)))


def random_unit_quat(rng, n: int) -> np.ndarray:
    """Uniformly distributed rotations, scalar last (normalised 4-D Gaussians)."""
    q = rng.standard_normal((n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def quat_of(matrices) -> np.ndarray:
    return Rotation.from_matrix(np.asarray(matrices)).as_quat()


def random_state(n: int = 64, seed: int = 0, wind=(0.0, 0.0, 0.0)) -> CloudState:
    """Random chaff states plus a few exact special cases at the end.

    Positions in a 200 m box, airspeeds 5-300 m/s in random directions, random
    attitudes, body angular velocities up to 2000 rad/s.  The last five chaffs:
    broadside (nd along the airspeed), edge-on (nd normal to it, flow along x_b),
    edge-on with the flow along z_b, zero airspeed, and zero airspeed and spin.
    """
    rng = np.random.default_rng(seed)
    wind = np.asarray(wind, float)
    pos = rng.uniform(-100.0, 100.0, (n, 3))
    pos[:, 1] += 150.0
    dirs = rng.standard_normal((n, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    vel = wind + rng.uniform(5.0, 300.0, n)[:, None] * dirs
    quat = random_unit_quat(rng, n)
    w_dir = rng.standard_normal((n, 3))
    w_dir /= np.linalg.norm(w_dir, axis=1, keepdims=True)
    omega = rng.uniform(0.0, 2000.0, n)[:, None] * w_dir
    ident = np.array([0.0, 0.0, 0.0, 1.0])  # body axes = ground axes: nd = +y
    special = [
        (ident, wind + [0.0, -40.0, 0.0], [0.0, 0.0, 0.0]),  # broadside, falling
        (ident, wind + [120.0, 0.0, 0.0], [0.0, 0.0, 0.0]),  # edge-on, flow along nl
        (ident, wind + [0.0, 0.0, 80.0], [0.0, 0.0, 0.0]),  # edge-on, flow along nh
        (quat[0], wind.copy(), [300.0, -200.0, 100.0]),  # zero airspeed, spinning
        (ident, wind.copy(), [0.0, 0.0, 0.0]),  # zero airspeed, at rest
    ]
    for k, (q, v, w) in enumerate(special, start=n - len(special)):
        quat[k], vel[k], omega[k] = q, v, w
    return CloudState(pos=pos, vel=vel, quat=quat, omega=omega, grounded=np.zeros(n, np.int32))


def mirror_state(st: CloudState) -> CloudState:
    """Image of a cloud in the plane z = 0.

    Positions and velocities: P x.  Triad: nl' = P nl, nd' = P nd and
    nh' = -P nh (so that nl' x nd' = nh' stays right-handed), i.e.
    R' = P R D with D = diag(1, 1, -1).  From dR/dt = R [w]x,
    dR'/dt = R' D [w]x D = R' [-D w]x, since D [w]x D = det(D) [D w]x: the body
    angular velocity maps to w' = -D w = (-wx, -wy, wz).
    """
    R = st.triad()
    R_m = P_MIRROR @ R @ P_MIRROR  # P R D with D = P as matrices
    return CloudState(pos=st.pos @ P_MIRROR, vel=st.vel @ P_MIRROR, quat=quat_of(R_m),
                      omega=st.omega * np.array([-1.0, -1.0, 1.0]),
                      grounded=st.grounded.copy())


def taken_after_check(monkeypatch, module, first: Path) -> None:
    """``module.check_output_dir`` checks, then another process takes the directory: it
    writes ``first`` (its first output file) with the text "theirs"."""
    check = module.check_output_dir

    def checked_then_taken(path, *args, **kwargs):
        got = check(path, *args, **kwargs)
        first.parent.mkdir(exist_ok=True)
        first.write_text("theirs")
        return got

    monkeypatch.setattr(module, "check_output_dir", checked_then_taken)
