"""Command line: ``taichi-chaff run | render | validate | bench | sweep | predict | calibrate |
compare | scenarios | warmup`` (also ``python -m taichi_chaff``).

Every bad input (a ``UserError``) ends with one line on stderr and exit code 2,
before anything is written. Any other exception is a bug: its traceback, a line
asking for a report, exit code 1. SIGTERM and SIGHUP stop a command as Ctrl-C does
(``KeyboardInterrupt`` where it stands), with exit code 128 + the signal's number.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import traceback
import warnings
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from pathlib import Path

from taichi_chaff.errors import ConfigError, RunWarning, UserError

EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT; SIGTERM and SIGHUP give 143 and 129
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))
REPORT_TO = "to the taichi-chaff developers"
QUIET = "no progress displays, tables or notes (errors and machine-readable output remain)"
SCENARIO = ("scenario YAML, or the name of a shipped one (see `taichi-chaff scenarios`); "
            "default: the embedded sled_0p7ma")


class _Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Each option's default after its help line, where there is one to show; epilogs as written."""

    def _get_help_string(self, action):
        if action.default in (None, [], "") or isinstance(action.default, bool):
            return action.help
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """One-line errors, defaults in the help, and --quiet after the command too."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, formatter_class=_Formatter, **kwargs)
        # SUPPRESS: a command's parser leaves the value of the top-level --quiet alone
        self.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help=QUIET)

    def error(self, message):  # one line, exit 2, no usage dump
        print(f"taichi-chaff: error: {message}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def _scenario(text: str) -> str:
    """A SCENARIO argument: a YAML path, or the name of a shipped scenario."""
    from taichi_chaff.scenario.load import resolve_scenario

    try:
        return resolve_scenario(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _sizes(text: str) -> list[int]:
    """Comma-separated chaff counts, ``1e3`` notation allowed."""
    try:
        sizes = [int(float(s)) for s in text.split(",")]
    except (ValueError, OverflowError):
        sizes = []
    if not sizes or min(sizes) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated counts >= 1, e.g. 1e3,1e4")
    return sizes


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: must be an integer >= 1")
    return value


def _command(sub, name: str, summary: str, *examples: str) -> argparse.ArgumentParser:
    """A command: ``summary`` in the list of commands and atop its help, ``examples`` below."""
    return sub.add_parser(name, help=summary, description=summary,
                          epilog="examples:\n" + "".join(f"  {e}\n" for e in examples))


def _arch(p: argparse.ArgumentParser) -> None:
    p.add_argument("--arch", choices=["cpu", "cuda", "vulkan", "auto"], default="cpu",
                   help="Taichi backend (auto: the best one available)")


def _dask(p: argparse.ArgumentParser) -> None:
    """Where the members of a sweep or a prediction run."""
    p.add_argument("--scheduler", help="tcp://host:port of an existing Dask scheduler")
    p.add_argument("--connect-timeout", type=float, default=5.0, metavar="SECONDS",
                   help="give up on --scheduler if it does not answer within this time")
    p.add_argument("--workers", type=int, default=None,
                   help="LocalCluster workers (default: one per core; 0 = serial)")


def _common(p: argparse.ArgumentParser) -> None:
    _arch(p)
    p.add_argument("--threads", type=int, default=None, help="CPU threads (default: all cores)")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="taichi-chaff", description="Burning-chaff cloud simulator on Taichi.",
                 epilog="examples:\n"
                        "  taichi-chaff scenarios                    # the shipped scenarios\n"
                        "  taichi-chaff run aircraft_0p8ma           # one of them, by name\n"
                        "  taichi-chaff run my.yaml --set chaff.count=5000\n"
                        "  taichi-chaff -q bench --sizes 1e3,1e4 > bench.json\n"
                        "  taichi-chaff COMMAND --help               # a command's options\n"
                        "  python -m taichi_chaff ...                # the same, as a module")
    from taichi_chaff.version import __version__

    ap.set_defaults(quiet=False)
    ap.add_argument("--version", action="version", version=f"taichi-chaff {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = _command(sub, "run", "simulate a scenario into a run directory",
                 "taichi-chaff run                        # the sled into runs/<timestamp>/",
                 "taichi-chaff run aircraft_0p8ma -o runs/aircraft",
                 "taichi-chaff run my.yaml --set chaff.count=5000 --set 'cameras=[]'",
                 "taichi-chaff run --print-config sled_0p7ma > my.yaml")
    r.add_argument("scenario", nargs="?", type=_scenario, help=SCENARIO)
    r.add_argument("-o", "--out", help="run directory, new or empty (default: runs/<timestamp>)")
    r.add_argument("--seed", type=int, help="override the scenario seed")
    r.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override one scenario value, e.g. aero.cp_arm=physical (repeatable)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar (the table remains)")
    r.add_argument("--print-config", action="store_true",
                   help="print the resolved scenario (every default, described) as YAML and exit")
    _common(r)
    rr = _command(sub, "render", "re-render a finished run's camera frames from its snapshots",
                  "taichi-chaff render runs/20250101-120000",
                  "taichi-chaff render runs/20250101-120000 --camera imager_1")
    rr.add_argument("run_dir", help="run directory written by `taichi-chaff run`")
    rr.add_argument("--camera", help="only this camera (default: all)")
    _common(rr)
    v = _command(sub, "validate", "compare with the paper's tables (writes validation.md); with "
                 "--plates, one plate with published experiments",
                 "taichi-chaff validate --seeds 5",
                 "taichi-chaff validate --count 200 -o quick.md   # a quick look",
                 "taichi-chaff validate --set aero.preset=physical -o physical.md",
                 "taichi-chaff validate --plates -o renders/plates",
                 "taichi-chaff validate --parts -o renders/parts")
    v.add_argument("-o", "--out",
                   help="the report (Markdown), also printed; default validation.md. With --plates "
                        "a new or empty directory, default plates/")
    v.add_argument("--count", type=int, default=1000, help="chaffs per validation run (not --plates)")
    v.add_argument("--seeds", type=int, default=1,
                   help="seeds per scenario, mean +- std (not --plates)")
    v.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override one value of both scenarios, e.g. aero.preset=physical "
                        "(repeatable; not --plates)")
    v.add_argument("--plates", action="store_true",
                   help="instead, the single-plate suite against published experiments "
                        "(docs/plates.md): free fall in still air (flutter and tumble), a pinned "
                        "plate in a wind (autorotation) and a release at Ma 0.7, for each preset; "
                        "prints the summary and writes plates.json, summary.csv, summary.md and "
                        "free_fall.png, autorotation.png, release.png to -o (several minutes)")
    v.add_argument("--parts", action="store_true",
                   help="instead, the parts of the cloud model against their laws (docs/plates.md): "
                        "one foil's relaxation (Lin, Letchford & Holmes 2006), the carrier's wake, "
                        "a packet's shedding; writes parts.json, summary.md, parts.png to -o")
    _common(v)
    b = _command(sub, "bench", "chaff-steps (or, with --render, frames) per second, as JSON",
                 "taichi-chaff bench --sizes 1e3,1e4 --steps 10 > bench.json",
                 "taichi-chaff bench --grid --sizes 1e4,1e5",
                 "taichi-chaff bench --render --sizes 1e3,1e5",
                 "taichi-chaff bench --compile > compile.json")
    b.add_argument("--sizes", type=_sizes,
                   help="chaff counts, for every section (default: 1e3,1e4,1e5,1e6 for the step, "
                        "1e4,1e5,1e6 for the neighbour search; with --render 1e3,1e5,1e6)")
    only = b.add_mutually_exclusive_group()
    only.add_argument("--render", action="store_true",
                      help="time the thermal-imager renderer (640 x 512 frames) instead")
    only.add_argument("--grid", action="store_true",
                      help="time only the neighbour search (grid against brute force and warp)")
    only.add_argument("--compile", action="store_true",
                      help="time the wait for compiled kernels: the default run from an empty kernel "
                           "cache and again, new chaff counts and the physical preset (minutes)")
    only.add_argument("--run", action="store_true",
                      help="time the sled simulation (0.2 s, or --duration) at each size (default "
                           "1e3,1e4,1e5), "
                           "with the machine's bandwidth and peak flops")
    b.add_argument("--duration", type=float, metavar="S",
                   help="with --run: the simulated seconds to time, beyond the every-step "
                        "refreshes of the dense phase (up to the scenario's 2 s: the projection "
                        "is then the measured time)")
    b.add_argument("--steps", type=_positive_int, default=20, help="steps per timing of the step")
    b.add_argument("--numpy-max", type=float, default=100_000,
                   help="largest N timed with the NumPy reference")
    _common(b)
    wu = _command(sub, "warmup", "compile the default run's kernels into the kernel cache, once per "
                  "machine, so that the first run starts at once", "taichi-chaff warmup")
    _common(wu)
    sw = _command(sub, "sweep", "parameter grid / Monte Carlo ensemble on Dask",
                  "taichi-chaff sweep --vary chaff.count=500,1000,2000 --seeds 4 -o sweep_count",
                  "taichi-chaff sweep aircraft_0p8ma --vary aero.cx0=0.005:0.02:4 --workers 0",
                  "taichi-chaff sweep --vary aero.cp_arm=physical,reversed --scheduler tcp://host:8786")
    sw.add_argument("scenario", nargs="?", type=_scenario, help=SCENARIO)
    sw.add_argument("--vary", action="append", default=[], metavar="KEY.PATH=V1,V2|LO:HI:N",
                    help="values of one scenario key: a list, or lo:hi:n for n even steps "
                         "(repeatable: the grid of all combinations)")
    sw.add_argument("--seeds", type=int, default=1, help="members per grid point")
    sw.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                    help="override one scenario value before the varied ones (repeatable)")
    _dask(sw)
    sw.add_argument("-o", "--out", default="sweep",
                    help="sweep directory (members/, sweep.nc); a stopped sweep resumes there")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    _arch(sw)
    pr = _command(sub, "predict", "prediction bands of the extents over the scenario's uncertainty:",
                  "taichi-chaff predict --members 64 -o pred_sled",
                  "taichi-chaff predict aircraft_0p8ma --members 16 --workers 0 --set 'cameras=[]'",
                  "taichi-chaff predict --measured compare/compare.csv --scheduler tcp://host:8786")
    pr.add_argument("scenario", nargs="?", type=_scenario, help=SCENARIO)
    pr.add_argument("--members", type=int, default=32,
                    help="ensemble members, >= 2 (a Latin hypercube over the uncertain inputs); "
                         "below 20 the outer quantiles of the band are rough")
    pr.add_argument("--measured", help="CSV with t, x_len, y_len[, z_len] (s, m) to compare with the band")
    pr.add_argument("--measured-camera", metavar="NAME",
                    help="with --images: compare --measured with the extents measured in this "
                         "camera's rendered frames (as compare measured the footage), not the "
                         "cloud's")
    pr.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                    help="override one scenario value (repeatable)")
    pr.add_argument("--images", action="store_true",
                    help="also band the extents compare measures in each camera's frames: renders "
                         "and segments every member's frames at the output times (about 0.2 s a "
                         "frame: a sled member with its two imagers takes about 1.5 times as long)")
    _dask(pr)
    pr.add_argument("-o", "--out", default="prediction",
                    help="output directory (bands.csv, members.nc, bands.png, report.md); "
                         "a stopped prediction resumes there")
    pr.add_argument("--no-progress", action="store_true", help="no progress bar")
    _arch(pr)
    c = _command(sub, "calibrate", "fit scenario parameters to measured extents",
                 "taichi-chaff calibrate --measured compare/compare.csv "
                 "--fit chaff.density_kg_m3=2000:9000",
                 "taichi-chaff calibrate aircraft_0p8ma --measured flight.csv --fit aero.cx0=0:0.05 "
                 "--holdout-after 1.0 -o cal")
    c.add_argument("scenario", nargs="?", type=_scenario, help=SCENARIO)
    c.add_argument("--measured", required=True, help="CSV with t, x_len, y_len[, z_len] (s, m)")
    c.add_argument("--fit", action="append", required=True, metavar="KEY.PATH=LO:HI",
                   help="a fitted scenario value and its bounds (repeatable)")
    c.add_argument("--seeds", type=int, default=3, help="seeds averaged at every evaluation")
    c.add_argument("--starts", type=int, default=3, help="quasi-random starting points of the fit")
    c.add_argument("--holdout-after", type=float, default=None, metavar="T",
                   help="fit the times up to T s only, and report the error of the later ones")
    c.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override one scenario value (repeatable)")
    c.add_argument("-o", "--out", default="calibration",
                   help="output directory (fitted_scenario.yaml, fit.csv, fit.json, report.md, fit.png)")
    _arch(c)
    cm = _command(sub, "compare", "measure the cloud in test footage (and against a run)",
                  "taichi-chaff compare footage.mp4 --camera imager.yaml",
                  "taichi-chaff compare frames/ --camera imager.yaml --run runs/20250101-120000 -o cmp")
    cm.add_argument("footage", help="video, folder of PNG/TIFF frames, or .npy stack")
    cm.add_argument("--camera", required=True, help="camera description YAML")
    cm.add_argument("--run", help="run directory to render through the same camera")
    cm.add_argument("--intensity", action="store_true",
                    help="require the radiant intensity (the camera YAML must give the detector gain)")
    cm.add_argument("-o", "--out", default="compare",
                    help="output directory (compare.csv, extents.png, montage.png, report.md)")
    _arch(cm)
    _command(sub, "scenarios", "list the shipped scenarios: name and description",
             "taichi-chaff scenarios", "taichi-chaff run aircraft_0p8ma")
    return ap


def _note(args, text: str) -> None:
    """An informational line on stdout, left out with --quiet."""
    if not args.quiet:
        print(text)


def _cmd_scenarios(args) -> int:
    from taichi_chaff.scenario.load import read_yaml_mapping, shipped_scenarios

    shipped = shipped_scenarios()
    width = max(map(len, shipped))
    for name, path in shipped.items():
        print(f"{name:<{width}}  {read_yaml_mapping(path).get('description', '')}")
    return 0


def _cmd_run(args) -> int:
    from taichi_chaff.driver.runner import run
    from taichi_chaff.driver.summary import print_summary
    from taichi_chaff.outdir import check_output_dir, claim_run_dir
    from taichi_chaff.scenario.load import describe, load_scenario

    overrides = list(args.set) + ([f"seed={args.seed}"] if args.seed is not None else [])
    sc = load_scenario(args.scenario, overrides)
    if args.print_config:
        print(describe(sc), end="")
        return 0
    with nullcontext(check_output_dir(args.out)) if args.out else claim_run_dir() as out:
        res = run(sc, out_dir=out, arch=args.arch, threads=args.threads,
                  progress=not (args.no_progress or args.quiet))
    if not args.quiet:
        print_summary(res)
    if res.interrupted:
        print(f"interrupted: {out} holds the times up to t = {res.times[-1]:.3f} s", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def _cmd_render(args) -> int:
    from taichi_chaff.driver.rerender import render_run
    from taichi_chaff.outdir import check_writable

    check_writable(Path(args.run_dir) / "frames", "render")
    n = render_run(args.run_dir, camera=args.camera, arch=args.arch, threads=args.threads)
    _note(args, f"{n} frames written to {Path(args.run_dir) / 'frames'}")
    return 0


def _cmd_validate(args) -> int:
    if args.plates and args.parts:
        raise ConfigError("give one of --plates and --parts")
    if args.plates or args.parts:
        flag = "--plates" if args.plates else "--parts"
        if args.count != 1000 or args.seeds != 1 or args.set:
            raise ConfigError(f"--count, --seeds and --set apply to the paper's tables, not to {flag}")
        if args.plates:
            from taichi_chaff.ops.plates import run_plates as suite
        else:
            from taichi_chaff.ops.parts import run_parts as suite
        out = Path(args.out or flag[2:])
        suite(out, arch=args.arch, threads=args.threads, quiet=args.quiet)
        files = ("plates.json, summary.csv, summary.md, plots" if args.plates
                 else "parts.json, summary.md, parts.png")
        _note(args, f"{flag[2:]} written to {out} ({files})")
        return 0
    from taichi_chaff.ops.validate import validate
    from taichi_chaff.scenario.load import load_scenario

    if args.seeds < 1 or args.count < 1:
        raise ConfigError("--seeds and --count must be >= 1")
    load_scenario(None, args.set)  # a bad --set: one line, before any run
    validate(Path(args.out or "validation.md"), count=args.count, arch=args.arch,
             threads=args.threads, seeds=list(range(1, args.seeds + 1)), quiet=args.quiet,
             overrides=args.set)
    return 0


def _cmd_bench(args) -> int:
    from taichi_chaff.heartbeat import Heartbeat, wanted

    if args.duration is not None and not args.run:
        raise ConfigError("--duration applies to --run only")
    with Heartbeat("bench") if wanted(args.quiet) else nullcontext():
        return _bench(args)


def _bench(args) -> int:
    if args.compile:
        from taichi_chaff.ops.bench_compile import bench_compile

        bench_compile(arch=args.arch, threads=args.threads)
    elif args.render:
        from taichi_chaff.ops.bench_render import bench_render

        bench_render(args.sizes, arch=args.arch, threads=args.threads)
    elif args.grid:
        from taichi_chaff.ops.bench_grid import print_grid_bench

        print_grid_bench(args.sizes, args.arch, args.threads)
    elif args.run:
        from taichi_chaff.ops.bench import bench_run

        bench_run(args.sizes, arch=args.arch, threads=args.threads,
                  **({} if args.duration is None else {"duration_s": args.duration}))
    else:
        from taichi_chaff.ops.bench import bench

        bench(args.sizes, steps=args.steps, numpy_max=int(args.numpy_max), arch=args.arch,
              threads=args.threads)
    return 0


def _cmd_warmup(args) -> int:
    from taichi_chaff.driver.warmup import warmup

    seconds = warmup(arch=args.arch, threads=args.threads)
    _note(args, f"the default run's kernels are in the kernel cache ({seconds:.1f} s)")
    return 0


def _cmd_sweep(args) -> int:
    from taichi_chaff.ops.sweep import MembersFailed, sweep

    if args.seeds < 1:
        raise ConfigError("--seeds: must be >= 1")
    try:
        out = sweep(args.scenario, args.vary, seeds=args.seeds, out=args.out,
                    scheduler=args.scheduler, workers=args.workers,
                    progress=not args.no_progress, quiet=args.quiet,
                    arch=args.arch, overrides=args.set, connect_timeout=args.connect_timeout)
    except MembersFailed as exc:  # each failed member has had its line
        print(f"taichi-chaff: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    _note(args, f"sweep written to {out} (members/, sweep.nc)")
    return 0


def _cmd_predict(args) -> int:
    from taichi_chaff.ops.predict import predict
    from taichi_chaff.ops.sweep import MembersFailed

    try:
        pred = predict(args.scenario, members=args.members, out=args.out, measured=args.measured,
                       scheduler=args.scheduler, workers=args.workers, overrides=args.set,
                       connect_timeout=args.connect_timeout, progress=not args.no_progress,
                       quiet=args.quiet, arch=args.arch, images=args.images,
                       measured_camera=args.measured_camera)
    except MembersFailed as exc:  # each failed member has had its line
        print(f"taichi-chaff: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    if pred.comparison is not None:
        _note(args, f"coverage of the measured points by the 5-95 % band: {pred.comparison.coverage:.0%}")
    _note(args, f"prediction written to {pred.out} (bands.csv, members.nc, bands.png, report.md)")
    return 0


def _cmd_calibrate(args) -> int:
    from taichi_chaff.ops.calibrate import calibrate, read_measured, write_outputs
    from taichi_chaff.outdir import check_output_dir

    read_measured(args.measured)  # fail fast, before any simulation
    if args.seeds < 1 or args.starts < 1:
        raise ConfigError("--seeds and --starts must be >= 1")
    check_output_dir(args.out)
    fit = calibrate(args.scenario, args.measured, args.fit, seeds=args.seeds, starts=args.starts,
                    holdout_after=args.holdout_after, overrides=args.set, arch=args.arch,
                    quiet=args.quiet)
    write_outputs(fit, args.scenario, args.measured, Path(args.out), overrides=args.set)
    for k, v, s in zip(fit.names, fit.value, fit.std):
        _note(args, f"{k} = {v:.5g} +- {s:.2g}")
    _note(args, f"report: {Path(args.out) / 'report.md'}")
    return 0


def _cmd_compare(args) -> int:
    import warnings

    from taichi_chaff.footage.compare import compare
    from taichi_chaff.footage.readers import FootageWarning
    from taichi_chaff.outdir import check_output_dir

    check_output_dir(args.out)
    with warnings.catch_warnings(record=True) as caught:  # shown only if compare succeeds
        warnings.simplefilter("always", FootageWarning)
        out = compare(args.footage, args.camera, out=args.out, run_dir=args.run, arch=args.arch,
                      intensity=args.intensity)
    for w in caught:
        if issubclass(w.category, FootageWarning):
            print(f"taichi-chaff: warning: {w.message}", file=sys.stderr)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    _note(args, f"comparison written to {out} (compare.csv, extents.png, montage.png, report.md)")
    return 0


@contextmanager
def stop_signals() -> Iterator[list[int]]:
    """SIGTERM and SIGHUP raise ``KeyboardInterrupt`` as Ctrl-C does, once: the signals
    after the first are only recorded, so that the stop it started completes. A signal
    ignored when the command starts (SIGHUP under ``nohup``) stays ignored. Yields the
    list of the signals received (in the main thread; elsewhere nothing is changed)."""
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return

    def stop(signum, frame):
        received.append(signum)
        if len(received) == 1:
            raise KeyboardInterrupt

    previous = {s: signal.signal(s, stop) for s in STOP_SIGNALS
                if signal.getsignal(s) is not signal.SIG_IGN}  # as under nohup: left ignored
    try:
        yield received
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _show_warning(message, category, filename, lineno, file=None, line=None, shown=warnings.showwarning):
    """A ``RunWarning`` as one ``taichi-chaff: warning:`` line; the others as Python shows them."""
    if issubclass(category, RunWarning):
        print(f"taichi-chaff: warning: {message}", file=sys.stderr)
    else:
        shown(message, category, filename, lineno, file, line)


def main(argv: list[str] | None = None) -> int:
    with stop_signals() as received, warnings.catch_warnings():
        warnings.showwarning = _show_warning
        rc = _main(argv)
    return 128 + received[0] if rc == EXIT_INTERRUPTED and received else rc


def _main(argv: list[str] | None) -> int:
    from taichi_chaff.heartbeat import NOTES_ENV

    args = build_parser().parse_args(argv)
    os.environ[NOTES_ENV] = "0" if args.quiet else "1"
    if getattr(args, "threads", None) is not None and args.threads < 1:
        print("taichi-chaff: error: --threads: must be >= 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    commands = {"run": _cmd_run, "render": _cmd_render, "validate": _cmd_validate,
                "sweep": _cmd_sweep, "predict": _cmd_predict, "calibrate": _cmd_calibrate,
                "compare": _cmd_compare, "bench": _cmd_bench, "scenarios": _cmd_scenarios,
                "warmup": _cmd_warmup}
    try:
        return commands[args.command](args)
    except UserError as exc:
        print(f"taichi-chaff: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except FloatingPointError as exc:  # a non-finite state: the user can fix it by dt
        print(f"taichi-chaff: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("taichi-chaff: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception:
        traceback.print_exc()
        print(f"taichi-chaff: internal error; please report it {REPORT_TO} with the command "
              "and the traceback above", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
