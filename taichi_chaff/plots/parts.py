"""The parts of the cloud model against published laws: ``taichi-chaff validate --parts``
(``parts.png``, docs/plates.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from taichi_chaff.plots.backend import pyplot


def plot_parts(rel: dict, wake: dict, shed: list[dict], lin_c: float, out: Path) -> None:
    """The foils' relaxation u / U against K x* with Lin et al.'s law (constant ``lin_c``)
    dotted, the wake's axis speed and half width with their far-wake laws, the packets'
    shedding with their ODE dotted."""
    fig = pyplot().Figure(figsize=(13, 4))
    ax = fig.add_subplot(131)
    for name, r in rel.items():
        c = r["curve"]
        line = ax.semilogx(c["k_x_star"], c["u_over_U"], label=f"{name} (K {r['K']:.2g}), median")[0]
        kx = np.geomspace(1e-3, 30, 200)
        ax.semilogx(kx, 1 - np.exp(-np.sqrt(2 * lin_c * kx)), ":", color=line.get_color())
    ax.set(xlabel="K x*", ylabel="u / U", title="foil relaxation (dotted: Lin et al. 2006)")
    ax.legend(fontsize=8)
    ax = fig.add_subplot(132)
    s = np.array(wake["s_m"])
    ax.loglog(s, wake["u_s_over_U"], label="u_s / U")
    ax.loglog(s, np.array(wake["half_width_m"]), label="r_h (m)")
    ax.loglog(s, wake["u_s_over_U"][-1] * (s / s[-1]) ** (-2 / 3), ":", label="s^-2/3")
    ax.loglog(s, wake["half_width_m"][-1] * (s / s[-1]) ** (1 / 3), ":", label="s^1/3")
    ax.set(xlabel="s behind the carrier (m)", title=f"wake, C_D A {wake['drag_area_m2']} m^2")
    ax.legend(fontsize=8)
    ax = fig.add_subplot(133)
    for sh in shed:
        t = np.array(sh["t_s"]) * 1e3
        case = f"wind {sh['wind_m_s'][0]:.0f}, start {sh['vel0_m_s'][1]:.0f} m/s"
        line = ax.plot(t, sh["count"], label=case)[0]
        ax.plot(t, sh["count_ode"], ":", color=line.get_color())
    ax.set(xlabel="t (ms)", ylabel="foils in the packet", title="shedding (dotted: the packet's ODE)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
