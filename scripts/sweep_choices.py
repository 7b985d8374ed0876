#!/usr/bin/env python
"""Sweep the open model choices and report the cloud extents at the paper's times.

Every variant is the scenario as shipped plus a list of ``key=value`` overrides (the
same syntax as ``taichi-chaff run --set``). For each variant and seed the script runs
the simulation and reports, at the times the paper quotes, the full (max - min)
extents and the 1-99 % percentile spans, next to the paper's simulated values
(sec. 5.1 for the aircraft, the "Simulation results" rows of Table 4 for the sled)
with the relative differences. A table is printed and ``sweep.csv`` is written to
the output directory.

The paper's sled simulation had no ground plane, so the sled variants are compared
with ``ground.enabled=false`` unless ``--ground`` is given.

Examples (docs/validation.md lists the commands behind every number)::

    # what each choice does, one at a time around the calibrated scenario (short, 300 chaffs)
    python scripts/sweep_choices.py --scenario sled --set choices --count 300 --duration 0.5 \
        --extra interference.every_steps=10 -o sweep_out

    # the shipped scenarios, 1000 chaffs to 2 s, seeds 1-5
    python scripts/sweep_choices.py --set final --count 1000 --seeds 1,2,3,4,5 -o final_out

    # one ad-hoc variant
    python scripts/sweep_choices.py --scenario sled --variant "aero.damping_scale=100" -o out
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

from taichi_chaff.driver.runner import run
from taichi_chaff.scenario.load import default_scenario_path
from taichi_chaff.validation.paper import read

SCENARIOS = {"sled": "sled_0p7ma.yaml", "aircraft": "aircraft_0p8ma.yaml"}
TIMES = (0.05, 0.2, 0.5, 0.8, 1.0, 1.5, 2.0)
AXES = ("x", "y", "z")

# One-at-a-time changes around the shipped (calibrated) scenarios: (label, overrides).
CHOICES = [
    ("shipped", []),
    ("uncalibrated", ["aero.cp_arm=physical", "chaff.density_kg_m3=7800", "aero.damping_scale=1",
                      "interference.combine=strongest"]),
    ("cp_arm=physical", ["aero.cp_arm=physical"]),
    ("damping_scale=1", ["aero.damping_scale=1"]),
    ("damping_scale=1000", ["aero.damping_scale=1000"]),
    ("damping_scale=1e4", ["aero.damping_scale=10000"]),
    ("density=7800 (steel)", ["chaff.density_kg_m3=7800"]),
    ("omega_disp=1000", ["launcher.omega_dispersion_rad_s=1000"]),
    ("speed_disp=0 (one speed)", ["launcher.speed_dispersion_m_s=0"]),
    ("attitude frame=ground", ["launcher.attitude.frame=ground"]),
    ("mach_scaling=prandtl_glauert", ["aero.mach_scaling=prandtl_glauert"]),
    ("stack_spacing=0.1 mm", ["launcher.stack_spacing_m=0.0001"]),
    ("stack_spacing=1 mm", ["launcher.stack_spacing_m=0.001"]),
    ("interference off", ["interference.enabled=false"]),
    ("combine=strongest", ["interference.combine=strongest"]),
    ("combine=sum", ["interference.combine=sum"]),
    ("overlap=half_disc", ["interference.overlap_reference=half_disc"]),
    ("rotation=euler", ["rotation.model=euler"]),
]
SETS = {
    "final": [("shipped", [])],
    "choices": CHOICES,
}


def paper_rows(scenario: str) -> dict[float, dict[str, float]]:
    """The paper's simulated extents {t: {"x": .., "y": .., "z": ..}} (missing axes absent)."""
    name = "table4_sim.csv" if scenario == "sled" else "sec51_extents.csv"
    out = {}
    for r in read(name):
        row = {}
        for ax in AXES:
            key = f"{ax}_len_m"
            if key in r.dtype.names:
                row[ax] = float(r[key])
        out[round(float(r["t_s"]), 3)] = row
    return out


def scenario_path(scenario: str) -> Path:
    return default_scenario_path().parent / SCENARIOS[scenario]


def run_variant(scenario: str, overrides: list[str], count: int, duration: float, seed: int,
                ground: bool, threads: int | None) -> tuple[list[dict], float]:
    ov = [f"chaff.count={count}", f"time.duration_s={duration}", f"seed={seed}",
          "output.snapshots=false"]
    if scenario == "sled" and not ground:
        ov.append("ground.enabled=false")
    ov += overrides
    res = run(scenario_path(scenario), overrides=ov, keep_snapshots=False, plots=False,
              threads=threads)
    rows = []
    for t in TIMES:
        if t > duration + 1e-9:
            continue
        e = res.at(t)
        rows.append({"t": t, **{k: e[k] for k in ("x_len", "y_len", "z_len", "x_span_1_99", "y_span_1_99",
                                                   "z_span_1_99", "grounded_frac")}})
    return rows, res.wall_time_s


def pct(ours: float, ref: float | None) -> float | None:
    return None if ref is None else 100.0 * (ours - ref) / ref


def sweep(scenarios, variants, count, duration, seeds, ground, threads, measure, out_dir):
    out_dir.mkdir(parents=True, exist_ok=True)
    fields = ["scenario", "variant", "overrides", "seed", "count", "ground", "t",
              "x_len", "y_len", "z_len", "x_span_1_99", "y_span_1_99", "z_span_1_99", "grounded_frac",
              "x_paper", "y_paper", "z_paper", "x_len_diff_pct", "y_len_diff_pct",
              "z_len_diff_pct", "x_span_1_99_diff_pct", "y_span_1_99_diff_pct", "z_span_1_99_diff_pct",
              "wall_s"]
    csv_path = out_dir / "sweep.csv"
    results = []
    with csv_path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        for scen in scenarios:
            paper = paper_rows(scen)
            for label, ov in variants:
                for seed in seeds:
                    try:
                        rows, wall = run_variant(scen, ov, count, duration, seed, ground, threads)
                    except FloatingPointError as exc:  # a variant that diverges: say so, go on
                        print(f"# {scen} | {label} | seed {seed}: {exc}", flush=True)
                        continue
                    for r in rows:
                        ref = paper.get(round(r["t"], 3), {})
                        rec = {"scenario": scen, "variant": label, "overrides": " ".join(ov),
                               "seed": seed, "count": count,
                               "ground": scen == "sled" and ground,
                               "wall_s": round(wall, 2), **r}
                        for ax in AXES:
                            rec[f"{ax}_paper"] = ref.get(ax)
                            for m in ("len", "span_1_99"):
                                d = pct(r[f"{ax}_{m}"], ref.get(ax))
                                rec[f"{ax}_{m}_diff_pct"] = None if d is None else round(d, 2)
                        w.writerow(rec)
                        results.append(rec)
                    fh.flush()
                    print(f"# {scen} | {label} | seed {seed}: {wall:.1f} s", file=sys.stderr)
    print_table(results, measure)
    print(f"\nwrote {csv_path}")
    return results


def print_table(results, measure):
    """Seed-mean extents per (scenario, variant, t), with the paper's values and the worst |diff|."""
    keys = []
    for r in results:
        k = (r["scenario"], r["variant"])
        if k not in keys:
            keys.append(k)
    for scen, label in keys:
        sel = [r for r in results if r["scenario"] == scen and r["variant"] == label]
        seeds = sorted({r["seed"] for r in sel})
        print(f"\n## {scen} | {label} | {measure} | seeds {','.join(map(str, seeds))}")
        print("| t (s) | X | paper | Y | paper | Z | paper | grounded | worst |")
        print("|---|---|---|---|---|---|---|---|---|")
        worst_all = 0.0
        for t in sorted({r["t"] for r in sel}):
            rt = [r for r in sel if r["t"] == t]
            cells, worst = [], None
            for ax in AXES:
                vals = np.array([r[f"{ax}_{measure}"] for r in rt])
                ref = rt[0][f"{ax}_paper"]
                s = f"{vals.mean():.1f}" + (f" ± {vals.std(ddof=1):.1f}" if len(vals) > 1 else "")
                cells += [s, "" if ref is None else f"{ref:.1f}"]
                if ref is not None:
                    d = abs(pct(vals.mean(), ref))
                    worst = d if worst is None else max(worst, d)
            g = np.mean([r["grounded_frac"] for r in rt])
            if worst is not None:
                worst_all = max(worst_all, worst)
            print(f"| {t:.2f} | " + " | ".join(cells) + f" | {100 * g:.0f}% | "
                  + ("" if worst is None else f"{worst:.0f}%") + " |")
        print(f"worst |diff| over the paper's times: {worst_all:.1f}%")


def plot(csv_paths, png: Path, variant: str | None = None) -> None:
    """Extents against time, seed mean with a +-1 std band, against the paper's points."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = load_csvs(csv_paths)
    variant = variant or rows[0]["variant"]
    rows = [r for r in rows if r["variant"] == variant]
    scen = rows[0]["scenario"]
    paper = paper_rows(scen)
    seeds = sorted({r["seed"] for r in rows})
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    colours = {"x": "tab:blue", "y": "tab:green", "z": "tab:red"}
    ts = sorted({float(r["t"]) for r in rows})
    for a in AXES:
        ref = [(t, p[a]) for t, p in sorted(paper.items()) if a in p]
        if not ref:
            continue
        for m, style in (("len", "-"), ("span_1_99", ":")):
            vals = np.array([[float(r[f"{a}_{m}"]) for r in rows if float(r["t"]) == t] for t in ts])
            mean = vals.mean(axis=1)
            label = f"{a.upper()} ours, " + ("max-min" if m == "len" else "1-99 % span")
            ax.plot(ts, mean, style, color=colours[a], marker="o" if m == "len" else None,
                    ms=3, label=label)
            if m == "len" and vals.shape[1] > 1:
                sd = vals.std(axis=1, ddof=1)
                ax.fill_between(ts, mean - sd, mean + sd, color=colours[a], alpha=0.15, lw=0)
        tr, vr = zip(*ref)
        vr = np.array(vr)
        ax.errorbar(tr, vr, yerr=0.2 * vr, fmt="s", color=colours[a], mfc="none", ms=7,
                    capsize=3, lw=0.8, label=f"{a.upper()} paper (sim.) ± 20 %")
    title = {"sled": "Rocket sled, 0.7 Ma (no ground, as the paper's simulation)",
             "aircraft": "Aircraft, 0.8 Ma (sec. 5.1)"}[scen]
    ax.set_title(f"{title}\n{rows[0]['count']} chaffs, seeds {', '.join(seeds)}; band: ±1 std over seeds",
                 fontsize=9)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("cloud extent (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png)
    plt.close(fig)
    print(f"wrote {png}")


def load_csvs(paths) -> list[dict]:
    rows = []
    for p in paths:
        with Path(p).open(encoding="utf-8") as fh:
            rows += list(csv.DictReader(fh))
    return rows


def comparison_table(rows: list[dict], variant: str | None = None) -> list[str]:
    """Markdown table of both measures (seed mean ± std) against the paper, as
    ``taichi-chaff validate`` prints it, from sweep.csv rows of one scenario."""
    from taichi_chaff.validation.report import extents_table

    variant = variant or rows[0]["variant"]
    rows = [r for r in rows if r["variant"] == variant]
    scen = rows[0]["scenario"]
    seeds = sorted({int(r["seed"]) for r in rows})
    ts = sorted({float(r["t"]) for r in rows})
    ext = {"t": np.array(ts)}
    for col in ("x_len", "y_len", "z_len", "x_span_1_99", "y_span_1_99", "z_span_1_99", "grounded_frac"):
        ext[col] = np.array([[float(next(r[col] for r in rows if int(r["seed"]) == s
                                         and float(r["t"]) == t)) for t in ts] for s in seeds])
    name = "table4_sim.csv" if scen == "sled" else "sec51_extents.csv"
    head = [f"{scen}, {rows[0]['count']} chaffs, seeds {', '.join(map(str, seeds))} "
            "(mean ± standard deviation), m", ""]
    return head + extents_table(ext, read(name), "xyz" if scen == "sled" else "xz")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", choices=["sled", "aircraft", "both"], default="both")
    ap.add_argument("--set", dest="set_name", choices=sorted(SETS), default="choices",
                    help="predefined list of variants (ignored when --variant is given)")
    ap.add_argument("--variant", action="append", default=[],
                    help="one variant as space-separated key=value overrides (repeatable)")
    ap.add_argument("--count", type=int, default=300)
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--seeds", default="1", help="comma-separated seeds")
    ap.add_argument("--ground", action="store_true",
                    help="keep the sled's ground plane (the paper's simulation had none)")
    ap.add_argument("--measure", choices=["len", "span_1_99"], default="len",
                    help="extent printed in the table: max-min (len) or 1-99 %% span (span_1_99)")
    ap.add_argument("--extra", action="append", default=[], metavar="KEY=VALUE",
                    help="override applied before every variant's own (repeatable), e.g. "
                         "interference.every_steps=10 to make an exploratory sweep cheaper")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("-o", "--out", default="sweep_out", help="output directory for sweep.csv")
    ap.add_argument("--plot-from", nargs="+", metavar="CSV",
                    help="only plot a sweep.csv written earlier (first variant unless --variant)")
    ap.add_argument("--png", default=None, help="output image of --plot-from")
    ap.add_argument("--table-from", nargs="+", metavar="CSV",
                    help="only print the comparison table of sweep.csv files written earlier "
                         "(merged, e.g. one file per seed)")
    args = ap.parse_args(argv)
    if args.table_from:
        print("\n".join(comparison_table(load_csvs(args.table_from),
                                         args.variant[0] if args.variant else None)))
        return
    if args.plot_from:
        plot(args.plot_from, Path(args.png or Path(args.plot_from[0]).with_suffix(".png")),
             args.variant[0] if args.variant else None)
        return
    scenarios = ["sled", "aircraft"] if args.scenario == "both" else [args.scenario]
    if args.variant:
        variants = [(v, v.split()) for v in args.variant]
    else:
        variants = SETS[args.set_name]
    if args.extra:
        variants = [(label, list(args.extra) + ov) for label, ov in variants]
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    t0 = time.perf_counter()
    sweep(scenarios, variants, args.count, args.duration, seeds, args.ground, args.threads,
          args.measure, Path(args.out))
    print(f"total wall time {time.perf_counter() - t0:.0f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
