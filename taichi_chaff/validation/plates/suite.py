"""``taichi-chaff validate --plates``: one plate at a time against published experiments.

Three comparisons (docs/plates.md gives the setups, the sources and the figures), one
module each: free fall in still air (``free_fall``), autorotation on a pin
(``autorotation``), the release at Mach 0.7 (``release``), on the common rig (``rig``).
Here: all three for every model, the summary table and the files.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict
from pathlib import Path

import numpy as np

from taichi_chaff.outdir import check_output_dir
from taichi_chaff.plots.plates import plot_autorotation, plot_free_fall, plot_release
from taichi_chaff.progress import Display
from taichi_chaff.validation.plates.autorotation import (
    SMITH_CD_MEAN,
    SMITH_CL_MEAN,
    SMITH_RATE,
    autorotation,
)
from taichi_chaff.validation.plates.free_fall import (
    BELMONTE_FR_C,
    BELMONTE_FR_C_ERR,
    SHIPPED_DENSITY,
    SWEEP_DENSITIES,
    FreeFallPoint,
    free_fall_point,
    free_fall_sweep,
    froude,
    rate_series,
    transition,
)
from taichi_chaff.validation.plates.release import EDGE_ON_DEG, release
from taichi_chaff.validation.plates.rig import label, models


def _fmt(x, spec=".2f") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def _shipped(points: list[FreeFallPoint]) -> FreeFallPoint:
    """The point of the schema's foil among a model's free-fall points."""
    return next(p for p in points if p.density_kg_m3 == SHIPPED_DENSITY)


def summary_rows(ff: dict, spun: dict, trans: dict, auto: dict, rel: dict) -> list[dict]:
    """One row per comparison and model: ours, the published value, a note."""
    rows = []
    for name in ff:
        shipped = _shipped(ff[name])
        s = spun[name]
        t = trans[name]
        fr_t = froude(shipped.terminal_m_s, shipped.chord_m)
        rows.append({"comparison": "free fall: flutter-to-tumble Fr_c", "model": name,
                     "ours": _fmt(t.froude), "published": "0.67 ± 0.05 (Belmonte et al. 1998)",
                     "note": t.note})
        rows.append({"comparison": f"free fall: the schema's foil ({SHIPPED_DENSITY:g} kg/m^3, "
                                   f"I* {shipped.i_star:.1f})", "model": name,
                     "ours": f"{shipped.state}, {shipped.descent_m_s:.2f} m/s, path "
                             f"{shipped.glide_deg:.0f} deg",
                     "published": f"tumbling: Fr {fr_t:.1f} on the broadside terminal speed "
                                  f"{shipped.terminal_m_s:.2f} m/s, above Fr_c",
                     "note": f"U / U_broadside {shipped.descent_m_s / shipped.terminal_m_s:.2f}; "
                             f"released spinning at omega l / (2 U) = {SMITH_RATE}: {s.state}, "
                             f"{s.descent_m_s:.2f} m/s"})
    for name, a in auto.items():
        k = int(np.argmin(np.abs(np.asarray(a.driven_rates) - SMITH_RATE)))
        rows.append({"comparison": "pinned plate in a wind: omega c / (2 V)", "model": name,
                     "ours": f"{a.rate_end:.3f} (released at {a.rate0:.2f})",
                     "published": "0.35 (Smith 1970, Re 240 000)",
                     "note": f"{a.turns:.1f} turns, then held at alpha {a.alpha_end_deg:.0f} deg; "
                             f"mean torque turned at 0.35: {a.driven_cm[k]:+.3f} q S c"})
        rows.append({"comparison": "pinned plate in a wind: mean CL / CD", "model": name,
                     "ours": f"{a.cl_mean:.2f} / {a.cd_mean:.2f} free; {a.driven_cl[k]:.2f} / "
                             f"{a.driven_cd[k]:.2f} turned at 0.35",
                     "published": "2.20 / 1.60 (Smith 1970)",
                     "note": "free: last tenth of the run; turned: mean over a revolution"})
    for name, r in rel.items():
        k0 = r.pitch_deg.index(0.0) if 0.0 in r.pitch_deg else 0
        d = np.asarray(r.distance_m)
        e = np.asarray(r.edge_on_s)
        rows.append({"comparison": "release at Ma 0.7: path to 10 % of the airspeed (m)",
                     "model": name, "ours": f"{d[k0]:.1f} at pitch 0; {d.min():.1f}-{d.max():.1f}",
                     "published": f"bounds: broadside {r.bound_broadside_m:.2f}, edge-on "
                                  f"{r.bound_edge_on_m:.0f} (without gravity)",
                     "note": "no published single-foil data at Ma 0.7"})
        rows.append({"comparison": f"release at Ma 0.7: time edge-on, alpha < {EDGE_ON_DEG:g} deg "
                                   "(s)", "model": name,
                     "ours": f"{e[k0]:.3f} at pitch 0; {e.min():.3f}-{e.max():.3f}",
                     "published": "-", "note": "before the airspeed falls to 10 %"})
    return rows


def _plain(x):
    """``x`` for strict JSON: NaN (a flight not ended within its run) as null, NumPy
    scalars as Python numbers."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return None if math.isnan(x) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    return x


def markdown_table(rows: list[dict]) -> str:
    keys = ("comparison", "model", "ours", "published", "note")
    out = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    out += ["| " + " | ".join(str(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(out)


def run_plates(out: Path, names: list[str] | None = None, densities=SWEEP_DENSITIES,
               arch: str = "cpu", threads: int | None = None, quiet: bool = False) -> list[dict]:
    """All three comparisons for every model of ``models()`` (or ``names``): prints the
    summary table, writes ``plates.json``, ``summary.csv``, ``summary.md`` and the plots
    ``free_fall.png``, ``autorotation.png``, ``release.png`` into ``out``."""
    out = check_output_dir(out)
    settings = models()
    names = names or list(settings)
    densities = tuple(sorted(set(densities) | {SHIPPED_DENSITY}))
    ff, spun, tracks, trans, auto, rel = {}, {}, {}, {}, {}, {}
    with Display("plates", len(names) * (len(densities) + 3), quiet) as display:
        for name in names:
            aero = settings[name]
            ff[name], tracks[name] = free_fall_sweep(name, aero, densities, display, arch=arch,
                                                     threads=threads)
            trans[name] = transition(ff[name])
            display.status(f"free fall, {name}: spinning at release")
            spun[name], _ = free_fall_point(name, aero, SHIPPED_DENSITY, spin_star=SMITH_RATE,
                                            arch=arch, threads=threads)
            display.advance()
            display.status(f"pinned plate, {name}")
            auto[name] = autorotation(name, aero)
            display.advance()
            display.status(f"release at Ma 0.7, {name}")
            rel[name], _ = release(name, aero, arch=arch, threads=threads)
            display.advance()
    rows = summary_rows(ff, spun, trans, auto, rel)
    out.mkdir(parents=True, exist_ok=True)
    rates = {n: rate_series(tracks[n][SHIPPED_DENSITY], _shipped(ff[n])) for n in names}
    plot_free_fall(ff, rates, out / "free_fall.png", (BELMONTE_FR_C, BELMONTE_FR_C_ERR), SHIPPED_DENSITY)
    plot_autorotation(auto, out / "autorotation.png", (SMITH_RATE, SMITH_CL_MEAN, SMITH_CD_MEAN))
    plot_release(rel, out / "release.png", EDGE_ON_DEG)
    data = {"models": {n: {"aero": settings[n], "label": label(n)} for n in names},
            "free_fall": {n: [{**asdict(p), "state": p.state} for p in ff[n]] for n in names},
            "free_fall_spinning": {n: {**asdict(spun[n]), "state": spun[n].state} for n in names},
            "transition": {n: asdict(trans[n]) for n in names},
            "autorotation": {n: asdict(auto[n]) for n in names},
            "release": {n: asdict(rel[n]) for n in names},
            "summary": rows}
    (out / "plates.json").write_text(json.dumps(_plain(data), indent=1) + "\n", encoding="utf-8")
    with open(out / "summary.csv", "w", newline="", encoding="utf-8") as f:
        wr = csv.DictWriter(f, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    text = markdown_table(rows)
    (out / "summary.md").write_text(text + "\n", encoding="utf-8")
    if not quiet:
        print(text)
    return rows
