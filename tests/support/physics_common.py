"""What the physics tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

import numpy as np

from taichi_chaff.physics.launcher import initial_cloud
from taichi_chaff.physics.solver import Simulation
from taichi_chaff.scenario.load import default_scenario_path

from helpers import max_rel_err, mirror_state, scenario

AIRCRAFT = str(default_scenario_path().with_name("aircraft_0p8ma.yaml"))


FIXED = "time.rtol=null"  # fixed steps of time.dt_s (docs/model.md, "Time stepping")


def mirror_pair(*overrides, nsteps=2000):
    """Fixed steps: adaptive ones are sized from the two images' errors, which agree only
    to rounding, and the tumbling foils amplify a different step to 1e-5."""
    sc = scenario(*overrides, FIXED, "chaff.count=200", "launcher.omega_dispersion_rad_s=300",
                  "launcher.speed_dispersion_m_s=1.0", source=AIRCRAFT)
    cloud = initial_cloud(sc)
    assert np.ptp(cloud.vel[:, 2]) > 1.0  # the aircraft case launches along +z
    runs = []
    for st in (cloud, mirror_state(cloud)):
        sim = Simulation(sc, state=st)
        sim.advance(nsteps)
        runs.append(sim.state())
    return cloud, runs[0], mirror_state(runs[1])


def check_mirror(cloud, a, b_mirrored, tol):
    assert np.ptp(a.pos[:, 2]) > 0.5  # the cloud spread in z, so the test has teeth
    assert max_rel_err(b_mirrored.pos - cloud.pos, a.pos - cloud.pos) < tol
    assert max_rel_err(b_mirrored.vel, a.vel) < tol
    assert max_rel_err(b_mirrored.omega, a.omega) < tol
    assert np.max(np.abs(b_mirrored.triad() - a.triad())) < tol
