"""``taichi-chaff validate``: our values next to the paper's (Table 1, sec. 5.1, Table 4).

The cloud sections give both extent measures, the full (max - min) extent and the
1-99 % percentile span (the reading of the paper's "diffusion length" that the shipped
scenarios are calibrated against, docs/validation.md), each with its difference from
the paper's simulated value.
With ``seeds`` every scenario runs once per seed and the tables give the seed mean
with the sample standard deviation.

The paper's sled simulation had no ground plane (sec. 5.2 blames the missing ground
for its error after 1 s), so Table 4 is compared with ``ground.enabled=false``; the
shipped sled scenario keeps its ground for prediction.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from taichi_chaff.driver.runner import run_whole
from taichi_chaff.errors import check_counts
from taichi_chaff.outdir import check_output_file
from taichi_chaff.physics.aero import load_table
from taichi_chaff.progress import Display
from taichi_chaff.scenario.load import default_scenario_path
from taichi_chaff.validation.paper import read

B_CHORD = 0.030  # Table 1 chord: sideslip 90 deg, flow along the 30 mm side
MEASURES = (("len", "max-min"), ("span_1_99", "1-99 % span"))


def _pct(ours: float, ref: float) -> str:
    return f"{100.0 * (ours - ref) / ref:+.0f}%"


def table1_section() -> list[str]:
    tab = load_table(None)
    rows = read("table1.csv")
    out = ["## Table 1 through the coefficient database (Ma 0.6, sideslip 90 deg)", "",
           "| alpha | cx' ours | Num. | Exp. | cy' ours | Num. | Exp. | xF ours (mm) | Num. | Exp. |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cx, cy, xf = (float(v) for v in tab.lookup(0.6, r["alpha_deg"], 90.0))
        out.append(f"| {r['alpha_deg']:.0f} | {cx:.3f} | {r['cx_num']:.3f} | {r['cx_exp']:.3f} | "
                   f"{cy:.3f} | {r['cy_num']:.3f} | {r['cy_exp']:.3f} | {1e3 * xf * B_CHORD:.2f} | "
                   f"{1e3 * r['xF_num_m']:.2f} | {1e3 * r['xF_exp_m']:.2f} |")
    return out


def _scenario(name: str) -> Path:
    return default_scenario_path().parent / name


def cloud_extents(name: str, count: int, seeds=None, overrides=(), display: Display | None = None,
                  **kw) -> dict[str, np.ndarray]:
    """Extents of scenario file ``name`` at every output time, one row per seed.

    Returns {column: array (n_seeds, n_times)} plus "t" (n_times,). ``seeds`` None
    keeps the scenario's own seed. ``display`` shows each run.
    """
    runs = []
    for seed in (seeds or [None]):
        ov = [f"chaff.count={count}", "output.snapshots=false", *overrides]
        if seed is not None:
            ov.append(f"seed={seed}")
        if display:
            display.status(", ".join([f"{Path(name).stem}: {count} chaffs", *overrides,
                                      "the scenario's seed" if seed is None else f"seed {seed}"]))
        runs.append(run_whole(_scenario(name), overrides=ov, keep_snapshots=False, plots=False, **kw))
        if display:
            display.advance()
    out = {c: np.array([r.extents[c] for r in runs]) for c in runs[0].extents}
    out["t"] = runs[0].times
    return out


def _at(ext: dict, col: str, t: float) -> np.ndarray:
    k = int(np.argmin(np.abs(ext["t"] - t)))
    return ext[col][:, k]


def _cell(vals: np.ndarray) -> str:
    return f"{vals.mean():.1f}" + (f" ± {vals.std(ddof=1):.1f}" if len(vals) > 1 else "")


def extents_table(ext: dict, ref_rows, axes: str, extra_grounded: bool = False) -> list[str]:
    """Ours (both measures) against the paper's per axis, with % differences of the mean."""
    head = "| t (s) |"
    rule = "|---|"
    for ax in axes:
        A = ax.upper()
        head += f" {A} max-min | {A} 1-99 % | {A} paper | diff max-min | diff 1-99 % |"
        rule += "---|---|---|---|---|"
    if extra_grounded:
        head += " grounded |"
        rule += "---|"
    out = [head, rule]
    worst = {m: 0.0 for m, _ in MEASURES}
    for r in ref_rows:
        t = float(r["t_s"])
        line = f"| {t:.2f} |"
        for ax in axes:
            ref = float(r[f"{ax}_len_m"])
            full, span = _at(ext, f"{ax}_len", t), _at(ext, f"{ax}_span_1_99", t)
            for m, v in (("len", full), ("span_1_99", span)):
                worst[m] = max(worst[m], abs(100.0 * (v.mean() - ref) / ref))
            line += (f" {_cell(full)} | {_cell(span)} | {ref:.1f} | {_pct(full.mean(), ref)} | "
                     f"{_pct(span.mean(), ref)} |")
        if extra_grounded:
            line += f" {100 * _at(ext, 'grounded_frac', t).mean():.0f}% |"
        out.append(line)
    out += ["", "Largest |difference|: " + ", ".join(
        f"{label} {worst[m]:.0f}%" for m, label in MEASURES) + "."]
    return out


def _seed_note(seeds) -> str:
    if seeds:
        return f"seeds {', '.join(map(str, seeds))}: mean ± standard deviation"
    return "the scenario's seed"


def sec51_section(count: int, seeds=None, overrides=(), **kw) -> list[str]:
    ext = cloud_extents("aircraft_0p8ma.yaml", count, seeds, overrides=list(overrides), **kw)
    out = [f"## Sec. 5.1, aircraft at 0.8 Ma ({count} chaffs, {_seed_note(seeds)}; m)", ""]
    return out + extents_table(ext, read("sec51_extents.csv"), "xz")


def table4_section(count: int, seeds=None, overrides=(), **kw) -> list[str]:
    ext = cloud_extents("sled_0p7ma.yaml", count, seeds,
                        overrides=["ground.enabled=false", *overrides], **kw)
    out = [f"## Table 4, rocket sled at 0.7 Ma: the paper's simulation rows ({count} chaffs, "
           f"{_seed_note(seeds)}; m)", "",
           "Compared without the ground plane, as the paper's simulation ran; the shipped "
           "scenario keeps the ground for prediction.", ""]
    return out + extents_table(ext, read("table4_sim.csv"), "xyz")


def validate(out: Path, count: int = 1000, arch: str = "cpu", threads: int | None = None,
             seeds: int = 1, quiet: bool = False, overrides=()) -> str:
    """Write the report to ``out`` and print it; ``quiet``: no progress display, no print.
    Each cloud runs with the seeds 1 to ``seeds``; ``overrides`` (``--set`` items, e.g.
    ``aero.preset=physical``) apply to both."""
    check_counts(1, count=count, seeds=seeds)
    check_output_file(out)
    seeds = list(range(1, seeds + 1))
    shipped = "as shipped" + (f", with {', '.join(overrides)}" if overrides else "")
    lines = ["# Validation against the paper", "",
             f"Generated by `taichi-chaff validate`; scenarios {shipped} (see docs/model.md "
             "and docs/validation.md).", ""]
    with Display("runs", 2 * len(seeds), quiet) as display:
        kw = dict(arch=arch, threads=threads, display=display, overrides=overrides)
        for section in (table1_section(), sec51_section(count, seeds, **kw),
                        table4_section(count, seeds, **kw)):
            lines += section + [""]
    text = "\n".join(lines)
    if not quiet:
        print(text)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    return text
