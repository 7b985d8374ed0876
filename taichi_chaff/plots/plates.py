"""The figures of ``taichi-chaff validate --plates`` (docs/plates.md): ``free_fall.png``,
``autorotation.png``, ``release.png``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from taichi_chaff.plots.backend import pyplot

_MARKS = {"steady": "o", "fluttering": "s", "tumbling": "^", "chaotic": "*", "unsettled": "x"}


def plot_free_fall(points: dict[str, list], rates: dict[str, tuple], path: Path,
                   fr_c: tuple[float, float], density: float) -> None:
    """Regimes against Fr, with Belmonte's transition ``fr_c`` (value, error); descent
    speed over the broadside terminal speed against I*; the rotation rate (t, rate) of
    ``rates`` of the schema's foil (``density``) after release. ``points``: each model's
    ``validation.plates.free_fall.FreeFallPoint`` of the sweep."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(16, 5))
    names = list(points)
    ax = axes[0]
    ax.axvspan(fr_c[0] - fr_c[1], fr_c[0] + fr_c[1], color="0.85")
    ax.axvline(fr_c[0], color="k", lw=1, label=f"Belmonte et al. 1998: Fr_c = {fr_c[0]:g} ± {fr_c[1]:g}")
    for j, name in enumerate(names):
        for p in points[name]:
            ax.scatter(p.froude, j, marker=_MARKS[p.regime], s=70, color=f"C{j}")
    for reg, m in _MARKS.items():
        ax.scatter([], [], marker=m, color="0.3", label=reg)
    ax.set_xscale("log")
    ax.set_yticks(range(len(names)), names)
    ax.set_ylim(-0.6, len(names) - 0.4)
    ax.set_xlabel("Fr = U / sqrt(g l), U the mean descent speed")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3)
    ax.set_title("regime of the free fall (I* swept)")
    ax = axes[1]
    for j, name in enumerate(names):
        ps = sorted(points[name], key=lambda p: p.i_star)
        ax.plot([p.i_star for p in ps], [p.descent_m_s / p.terminal_m_s for p in ps], label=name,
                **_style(j))
    ax.axhline(1.0, color="k", lw=1, ls="--", label="broadside terminal speed")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("I* = rho_s h / (rho_f l)")
    ax.set_ylabel("descent speed / sqrt(2 m g / (rho S C_N))")
    ax.legend(fontsize=7)
    ax.set_title("descent speed (median of the foils)")
    ax = axes[2]
    for j, name in enumerate(names):
        if name not in rates:
            continue
        t, rate = rates[name]
        p = next(q for q in points[name] if q.density_kg_m3 == density)
        st = _style(j)
        ax.plot(t, rate, color=st["color"], ls=st["ls"], lw=1, label=f"{name}: {p.state}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("omega l / (2 U_broadside)")
    ax.set_title(f"schema's foil, {density:g} kg/m^3, released at 2 deg")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _style(j: int) -> dict:
    """Line style of the j-th model: colour, marker and size, so that curves that coincide
    stay visible (the larger markers under the smaller)."""
    return dict(color=f"C{j}", marker="os^D"[j % 4], markersize=10 - 2 * (j % 4),
                ls=("-", "--", "-.", ":")[j % 4])


def plot_autorotation(results: dict, path: Path, smith: tuple[float, float, float]) -> None:
    """The plate turned at constant rates: mean torque, lift and drag; the free plate's
    rate after its release at Smith's. ``results``: each model's
    ``validation.plates.autorotation.Autorotation``; ``smith``: Smith's rate
    omega c / (2 V), mean lift and mean drag coefficients."""
    rate, cl, cd = smith
    plt = pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(19, 4.8))
    for j, (name, a) in enumerate(results.items()):
        st = _style(j)
        axes[0].plot(a.driven_rates, a.driven_cm, label=name, **st)
        axes[1].plot(a.driven_rates, a.driven_cl, label=name, **st)
        axes[2].plot(a.driven_rates, a.driven_cd, label=name, **st)
        axes[3].plot(a.series_flow_times, a.series_rate, color=st["color"], ls=st["ls"], label=name)
    axes[0].axhline(0.0, color="k", lw=1)
    axes[0].axvline(rate, color="k", ls="--", lw=1, label=f"Smith 1970: free at {rate:g}")
    axes[0].set_yscale("symlog", linthresh=1e-3)
    axes[0].set_ylabel("mean torque / (q S c)   (> 0: the flow drives)")
    axes[1].plot([rate], [cl], "ks", label=f"Smith 1970: mean {cl:.2f}")
    axes[1].set_ylabel("mean lift coefficient (Magnus sense)")
    axes[2].plot([rate], [cd], "ks", label=f"Smith 1970: mean {cd:.2f}")
    axes[2].set_ylabel("mean drag coefficient")
    for ax in axes[:3]:
        ax.set_xlabel("imposed rate omega c / (2 V)")
        ax.legend(fontsize=7)
    axes[0].set_title("plate turned at a constant rate")
    axes[3].axhline(rate, color="k", ls="--", lw=1, label=f"Smith 1970: {rate:g}")
    axes[3].set_xlabel("flow times t V / c")
    axes[3].set_ylabel("omega c / (2 V)")
    axes[3].set_title(f"free on its pin, released at {rate:g}")
    axes[3].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_release(results: dict, path: Path, edge_on_deg: float) -> None:
    """Each model's path through the air and time edge-on (alpha below ``edge_on_deg``)
    against the initial pitch, with the broadside and edge-on bounds of the path;
    ``results``: each model's ``validation.plates.release.Release``."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8))
    for j, (name, r) in enumerate(results.items()):
        axes[0].plot(r.pitch_deg, r.distance_m, label=name, **_style(j))
        axes[1].plot(r.pitch_deg, np.maximum(r.edge_on_s, 1e-4), label=name, **_style(j))
    r = next(iter(results.values()))
    axes[0].axhline(r.bound_broadside_m, color="k", ls="--", lw=1, label="broadside: L ln 10")
    axes[0].axhline(r.bound_edge_on_m, color="k", ls=":", lw=1, label="edge-on (cx0): L ln 10")
    axes[0].set_yscale("log")
    axes[0].set_ylabel("path through the air until 10 % of the airspeed (m)")
    axes[1].set_yscale("log")
    axes[1].set_ylabel(f"time with alpha < {edge_on_deg:g} deg (s; 1e-4: none)")
    for ax in axes:
        ax.set_xlabel("initial pitch (deg; alpha at release = |pitch - 6 deg|)")
        ax.legend(fontsize=7)
    axes[0].set_title("release at Ma 0.7 (sled), one foil per pitch")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

