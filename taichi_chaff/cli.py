"""Command line: ``taichi-chaff run | render | validate | bench | sweep | predict | calibrate |
compare | scenarios | warmup`` (also ``python -m taichi_chaff``); the parser and its options are
declared in ``cli_options``.

Every bad input (a ``UserError``) ends with one line on stderr and exit code 2,
before anything is written. Any other exception is a bug: its traceback, a line
asking for a report, exit code 1. SIGTERM and SIGHUP stop a command as Ctrl-C does
(``KeyboardInterrupt`` where it stands), with exit code 128 + the signal's number.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import traceback
import warnings
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from pathlib import Path

from taichi_chaff.cli_options import EXIT_BAD_INPUT, build_parser, given
from taichi_chaff.errors import RunWarning, UserError

EXIT_FAILURE = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT; SIGTERM and SIGHUP give 143 and 129
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))
REPORT_TO = "to the taichi-chaff developers"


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
    if args.plates or args.parts:
        flag = "--plates" if args.plates else "--parts"
        if given(args, "count", "seeds") or args.set:
            raise UserError(f"--count, --seeds and --set apply to the paper's tables, not to {flag}")
        if args.plates:
            from taichi_chaff.validation.plates.suite import run_plates as suite
        else:
            from taichi_chaff.validation.parts import run_parts as suite
        out = Path(args.out or flag[2:])
        suite(out, arch=args.arch, threads=args.threads, quiet=args.quiet)
        files = ("plates.json, summary.csv, summary.md, plots" if args.plates
                 else "parts.json, summary.md, parts.png")
        _note(args, f"{flag[2:]} written to {out} ({files})")
        return 0
    from taichi_chaff.scenario.load import load_scenario
    from taichi_chaff.validation.report import validate

    load_scenario(None, args.set)  # a bad --set: one line, before any run
    validate(Path(args.out or "validation.md"), arch=args.arch, threads=args.threads,
             quiet=args.quiet, overrides=args.set, **given(args, "count", "seeds"))
    return 0


def _cmd_bench(args) -> int:
    from taichi_chaff.heartbeat import Heartbeat, wanted

    if args.duration_s is not None and not args.run:
        raise UserError("--duration applies to --run only")
    with Heartbeat("bench") if wanted(args.quiet) else nullcontext():
        return _bench(args)


def _bench(args) -> int:
    if args.compile:
        from taichi_chaff.bench.compile import bench_compile

        bench_compile(arch=args.arch, threads=args.threads)
    elif args.render:
        from taichi_chaff.bench.render import bench_render

        bench_render(args.sizes, arch=args.arch, threads=args.threads)
    elif args.grid:
        from taichi_chaff.bench.grid import print_grid_bench

        print_grid_bench(args.sizes, args.arch, args.threads)
    elif args.run:
        from taichi_chaff.bench.throughput import bench_run

        bench_run(args.sizes, arch=args.arch, threads=args.threads, **given(args, "duration_s"))
    else:
        from taichi_chaff.bench.throughput import bench

        bench(args.sizes, arch=args.arch, threads=args.threads, **given(args, "steps", "numpy_max"))
    return 0


def _cmd_warmup(args) -> int:
    from taichi_chaff.driver.warmup import warmup

    seconds = warmup(arch=args.arch, threads=args.threads)
    _note(args, f"the default run's kernels are in the kernel cache ({seconds:.1f} s)")
    return 0


def _cmd_sweep(args) -> int:
    from taichi_chaff.ensembles.sweep import MembersFailed, sweep

    try:
        out = sweep(args.scenario, args.vary, out=args.out, scheduler=args.scheduler,
                    workers=args.workers, progress=not args.no_progress, quiet=args.quiet,
                    arch=args.arch, overrides=args.set, **given(args, "seeds", "connect_timeout"))
    except MembersFailed as exc:  # each failed member has had its line
        print(f"taichi-chaff: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    _note(args, f"sweep written to {out} (members/, sweep.nc)")
    return 0


def _cmd_predict(args) -> int:
    from taichi_chaff.ensembles.predict import predict
    from taichi_chaff.ensembles.sweep import MembersFailed

    try:
        pred = predict(args.scenario, out=args.out, measured=args.measured, scheduler=args.scheduler,
                       workers=args.workers, overrides=args.set, progress=not args.no_progress,
                       quiet=args.quiet, arch=args.arch, images=args.images,
                       measured_camera=args.measured_camera,
                       **given(args, "members", "connect_timeout"))
    except MembersFailed as exc:  # each failed member has had its line
        print(f"taichi-chaff: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    if pred.comparison is not None:
        _note(args, f"coverage of the measured points by the 5-95 % band: {pred.comparison.coverage:.0%}")
    _note(args, f"prediction written to {pred.out} (bands.csv, members.nc, bands.png, report.md)")
    return 0


def _cmd_calibrate(args) -> int:
    from taichi_chaff.ensembles.calibrate import calibrate, read_measured, write_outputs
    from taichi_chaff.outdir import check_output_dir

    read_measured(args.measured)  # fail fast, before any simulation
    check_output_dir(args.out)
    fit = calibrate(args.scenario, args.measured, args.fit, holdout_after=args.holdout_after,
                    overrides=args.set, arch=args.arch, quiet=args.quiet,
                    **given(args, "seeds", "starts"))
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
                      intensity=args.intensity, quiet=args.quiet)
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
