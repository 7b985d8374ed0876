"""The parts of the cloud model, each against its published law or its derivation
(``taichi-chaff validate --parts``; docs/plates.md, "The parts of the cloud model"):

- one foil released at the carrier's speed against Lin, Letchford & Holmes's law for
  plates released into a wind (J. Wind Eng. Ind. Aerodyn. 94, 2006, 51-76):
  u/U = 1 - exp(-sqrt(2 C K x*)), C = 0.91, K = rho U^2 A / (2 m g), x* = g x / U^2;
- the carrier's wake along its axis against the similarity laws u_s ~ s^(-2/3),
  r_h ~ s^(1/3) (Pope 2000, sec. 5.4.4);
- a packet shedding in a wind and falling in still air against the packet's ODE with a
  continuous foil count.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from taichi_chaff.outdir import check_output_dir
from taichi_chaff.physics.atmosphere import isa
from taichi_chaff.physics.launcher import CloudState, carrier_speed
from taichi_chaff.physics.packets import PacketModel, layout
from taichi_chaff.physics.solver import G0, Simulation
from taichi_chaff.physics.wake import WakeModel
from taichi_chaff.plots.parts import plot_parts
from taichi_chaff.scenario.load import load_scenario

LIN_C = 0.91  # Lin, Letchford & Holmes 2006, their fit
LEVELS = (0.5, 0.9)  # u/U at which the distances are compared
# Tolerance on the distance to each level: the law was fitted on plates of K of order
# 1-100 and is used here at K 4.5e3-1.3e4
LIN_FACTOR = 2.5
FOILS = {"aluminium": 2700.0, "iron": 7800.0}
BASE = ["cameras=[]", "aero.preset=physical", "interference.enabled=false", "ground.enabled=false"]


def lin_law_distance(level: float, K: float, speed: float) -> float:
    """x at which Lin et al.'s law reaches u/U = level, m."""
    return np.log(1.0 / (1.0 - level)) ** 2 / (2.0 * LIN_C * K) * speed**2 / G0


def relaxation(density: float, n: int = 32, duration: float = 0.2, arch: str = "cpu",
               threads: int | None = None) -> dict:
    """n foils of the physical preset released at the carrier's speed in still air, at the
    launcher's random attitudes, without interference: the distances (in the carrier's
    frame, the wind frame of the experiments) at which u/U = 1 - V_x/U reaches LEVELS."""
    sc = load_scenario(None, [*BASE, f"chaff.count={n}", f"chaff.density_kg_m3={density}",
                              "launcher.speed_m_s=0", "launcher.speed_dispersion_m_s=0",
                              f"time.duration_s={duration}"])
    speed = carrier_speed(sc)
    rho = isa(sc.atmosphere.altitude_m, sc.atmosphere.temperature_offset_k).density_kg_m3
    K = rho * speed**2 * sc.chaff.side_a_m * sc.chaff.side_b_m / (2.0 * sc.chaff.mass_kg * G0)
    u, x = [], []
    with Simulation(sc, arch=arch, threads=threads) as sim:
        x0 = sim.state().pos[:, 0].copy()
        while sim.time < duration - 1e-12:
            sim.advance(20)
            st = sim.state()
            u.append(1.0 - st.vel[:, 0] / speed)
            x.append(speed * sim.time - (st.pos[:, 0] - x0))
    u, x = np.array(u), np.array(x)
    out = {"density_kg_m3": density, "K": K, "speed_m_s": speed, "levels": {}}
    for level in LEVELS:
        reach = np.array([np.interp(level, np.maximum.accumulate(u[:, j]), x[:, j]) if u[:, j].max() >= level
                          else np.nan for j in range(n)])  # NaN: not reached within the duration
        out["levels"][level] = {"ours_median_m": float(np.median(reach)), "ours_min_m": float(reach.min()),
                                "ours_max_m": float(reach.max()),
                                "law_m": float(lin_law_distance(level, K, speed))}
    out["curve"] = {"k_x_star": (K * G0 * np.median(x, axis=1) / speed**2).tolist(),
                    "u_over_U": np.median(u, axis=1).tolist()}
    return out


HOERNER_CUBE = {0.0: 1.05, 45.0: 0.80}  # a cube face-on and edge-on (Hoerner 1965, ch. 3)
BRICK_TOL = 0.15


def brick_drag(yaw_deg=np.linspace(0.0, 45.0, 46)) -> dict:
    """The packet's drag law (the crossflow principle on each body axis, physics/packets.py)
    on a cube, its faces at ``packets.cd_end`` = ``cd_side`` = 1.05 (Hoerner's cube
    face-on), turned about an axis in a face: the drag coefficient on the face area at each
    yaw, against Hoerner's cube edge-on (0.80 at 45 deg), which the law was not given."""
    sc = load_scenario(None, [*BASE, "packets.enabled=true", "packets.cd_end=1.05", "packets.cd_side=1.05"])
    pk = PacketModel.of(sc)
    side = pk.side_a  # a x a x a: one foil of pitch a, b = a
    cube = PacketModel(mass=pk.mass, side_a=side, side_b=side, pitch=side, cd_end=pk.cd_end,
                       cd_side=pk.cd_side, shed=pk.shed)
    yaw = np.radians(np.asarray(yaw_deg, float))
    R = Rotation.from_rotvec(np.outer(yaw, [0.0, 1.0, 0.0])).as_matrix()
    vr = np.tile([1.0, 0.0, 0.0], (len(yaw), 1))
    f = cube.force(vr, R, np.ones(len(yaw)), 2.0)  # q = 1
    cd = -f[:, 0] / side**2
    return {"yaw_deg": list(np.degrees(yaw)), "cd": cd.tolist(),
            "hoerner": {str(k): v for k, v in HOERNER_CUBE.items()},
            "cd_at": {str(k): float(np.interp(k, np.degrees(yaw), cd)) for k in HOERNER_CUBE}}


def wake_axis(drag_area: float = 0.6) -> dict:
    """The wake of a carrier of C_D A = drag_area (m^2) at the sled's speed along its axis:
    the centre-line deficit and the half-width against the far-wake power laws."""
    sc = load_scenario(None, [*BASE, "carrier.wake.enabled=true", f"carrier.wake.drag_area_m2={drag_area}"])
    w = WakeModel.of(sc, carrier_speed(sc))
    s = np.geomspace(0.1, 300.0, 60)
    u0 = w.deficit(s, 0.0)
    rh = np.cbrt(w.k * (s + w.s0))
    return {"drag_area_m2": drag_area, "speed_m_s": w.speed, "s_m": s.tolist(),
            "u_s_over_U": (u0 / w.speed).tolist(), "half_width_m": rh.tolist(),
            "far_slope_u": float(np.polyfit(np.log(s[-10:]), np.log(u0[-10:]), 1)[0]),
            "far_slope_r": float(np.polyfit(np.log(s[-10:]), np.log(rh[-10:]), 1)[0])}


def packet_ode(sc, vel0, nd, n0: int, wind, times) -> tuple[np.ndarray, np.ndarray]:
    """The packet's velocity and continuous foil count at ``times``:
    dv/dt = F(v - U, n) / (n m) + g, dn/dt = -rate(v - U), at a fixed attitude of normal nd."""
    pk = PacketModel.of(sc)
    rho = isa(sc.atmosphere.altitude_m, sc.atmosphere.temperature_offset_k).density_kg_m3
    R = Rotation.align_vectors([nd], [[0.0, 1.0, 0.0]])[0].as_matrix()[None]

    def rhs(t, y):
        vr = (y[:3] - wind)[None]
        f = pk.force(vr, R, np.array([y[3]]), rho)[0]
        return [*(f / (y[3] * pk.mass) + [0.0, -G0, 0.0]), -pk.shed_rate(vr, np.atleast_2d(nd), rho)[0]]

    sol = solve_ivp(rhs, (0.0, times[-1]), [*vel0, n0], t_eval=times, rtol=1e-9, atol=1e-9)
    return sol.y[:3].T, sol.y[3]


def shedding(wind, vel0, n0: int = 300, duration: float = 0.06, arch: str = "cpu",
             threads: int | None = None) -> dict:
    """A packet of n0 foils lying flat (normal up), at vel0 in a wind: the kernel's foil
    count and velocity against ``packet_ode``."""
    sc = load_scenario(None, [*BASE, f"chaff.count={n0}", "packets.enabled=true",
                              f"atmosphere.wind_m_s=[{wind[0]}, {wind[1]}, {wind[2]}]"])
    lay = layout(n0, None)
    st = CloudState(pos=np.tile([0.0, 100.0, 0.0], (n0, 1)), vel=np.tile(vel0, (n0, 1)).astype(float),
                    quat=np.tile([0.0, 0.0, 0.0, 1.0], (n0, 1)), omega=np.zeros((n0, 3)),
                    grounded=np.zeros(n0, np.int32))
    times, count, vel = [], [], []
    with Simulation(sc, arch=arch, threads=threads, state=st, layout=lay) as sim:
        steps = round(duration / sc.time.dt_s)
        for _ in range(30):
            sim.advance(steps // 30)
            times.append(sim.time)
            count.append(sim.packed())
            vel.append(sim.state().vel[lay.leaders[0]])
    v_ode, n_ode = packet_ode(sc, np.asarray(vel0, float), np.array([0.0, 1.0, 0.0]), n0,
                              np.asarray(wind, float), np.array(times))
    rel = np.linalg.norm(np.array(vel) - v_ode, axis=1) / np.linalg.norm(v_ode - wind, axis=1)
    return {"wind_m_s": list(wind), "vel0_m_s": list(vel0), "n0": n0, "t_s": times, "count": count,
            "count_ode": n_ode.tolist(), "max_count_diff": float(np.max(np.abs(np.array(count) - n_ode))),
            "max_rel_vel_diff": float(np.max(rel))}


def summary(rel: dict, brick: dict, wake: dict, shed: list[dict]) -> list[str]:
    lines = ["| part | case | ours | published or derived | within |", "|---|---|---|---|---|"]
    for name, r in rel.items():
        for level, v in r["levels"].items():
            ok = 1 / LIN_FACTOR <= v["ours_median_m"] / v["law_m"] <= LIN_FACTOR
            spread = f"{v['ours_min_m']:.2f}-{v['ours_max_m']:.2f}"
            lines.append(f"| foil relaxation to u/U = {level} | {name}, K = {r['K']:.3g} | "
                         f"{v['ours_median_m']:.2f} m (median; {spread}) | "
                         f"{v['law_m']:.2f} m (Lin et al. 2006, C = {LIN_C}) | "
                         f"{'yes' if ok else 'no'} (factor {LIN_FACTOR}) |")
    for yaw, ref in brick["hoerner"].items():
        ours = brick["cd_at"][yaw]
        ok = abs(ours / ref - 1) <= BRICK_TOL
        lines.append(f"| packet drag (crossflow principle) | a cube at yaw {float(yaw):.0f} deg | "
                     f"C_D {ours:.2f} | "
                     f"{ref:.2f} (Hoerner 1965; 0 deg is the input) | {'yes' if ok else 'no'} "
                     f"({100 * BRICK_TOL:.0f} %) |")
    lines.append(f"| wake decay far behind | C_D A = {wake['drag_area_m2']} m^2 | "
                 f"u_s ~ s^{wake['far_slope_u']:.3f}, "
                 f"r_h ~ s^{wake['far_slope_r']:.3f} | s^-0.667, s^0.333 (Pope 2000) | "
                 f"{'yes' if abs(wake['far_slope_u'] + 2 / 3) < 0.02 else 'no'} (0.02) |")
    for s in shed:
        ok = s["max_count_diff"] <= 1.0 and s["max_rel_vel_diff"] <= 2e-3
        lines.append(f"| packet shedding | wind {s['wind_m_s']} m/s, start {s['vel0_m_s']} m/s | "
                     f"{s['n0'] - s['count'][-1]} foils by {s['t_s'][-1]:.2f} s | "
                     f"ODE: {s['n0'] - s['count_ode'][-1]:.1f}; count within "
                     f"{s['max_count_diff']:.2f}, velocity within {100 * s['max_rel_vel_diff']:.2f} % | "
                     f"{'yes' if ok else 'no'} (1 foil, 0.2 %) |")
    return lines


def run_parts(out: Path, arch: str = "cpu", threads: int | None = None, quiet: bool = False) -> list[str]:
    """Every part's comparison: prints the summary, writes ``parts.json``, ``summary.md``
    and ``parts.png`` into ``out``."""
    out = check_output_dir(out)
    rel = {name: relaxation(d, arch=arch, threads=threads) for name, d in FOILS.items()}
    brick = brick_drag()
    wake = wake_axis()
    shed = [shedding((100.0, 0.0, 0.0), (0.0, 0.0, 0.0), arch=arch, threads=threads),
            shedding((0.0, 0.0, 0.0), (0.0, -30.0, 0.0), arch=arch, threads=threads)]
    lines = summary(rel, brick, wake, shed)
    out.mkdir(parents=True, exist_ok=True)
    plot_parts(rel, wake, shed, LIN_C, out / "parts.png")
    data = {"relaxation": rel, "brick": brick, "wake": wake, "shedding": shed}
    (out / "parts.json").write_text(json.dumps(data, indent=1, default=float) + "\n", encoding="utf-8")
    (out / "summary.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    if not quiet:
        print("\n".join(lines))
    return lines
