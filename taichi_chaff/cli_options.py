"""The command line's declarations: the parser of ``taichi-chaff``, its commands and
their options.

Every count and range is checked here, by its argparse type, so that a bad value is
argparse's one line and exit code 2 before any command starts. An option whose value
the library has a default for is declared with ``None`` and passed on only when given
(``given``); its help states the library's default.
"""

from __future__ import annotations

import argparse
import math
import sys

EXIT_BAD_INPUT = 2
QUIET = "no progress displays, tables or notes (errors and machine-readable output remain)"
SCENARIO = ("scenario YAML, or the name of a shipped one (see `taichi-chaff scenarios`); "
            "default: the embedded sled_0p7ma")
SET = "override one scenario value (repeatable)"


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


# ------------------------------------------------------------------ the types of values


def _integer(text: str) -> int | None:
    """``text`` as an integer (``1e3`` notation allowed), or None."""
    try:
        value = float(text)
    except ValueError:
        return None
    return int(value) if math.isfinite(value) and value.is_integer() else None


def count(least: int = 1):
    """The argparse type of a count: an integer >= ``least``."""
    def parse(text: str) -> int:
        value = _integer(text)
        if value is None or value < least:
            raise argparse.ArgumentTypeError(f"{text!r}: must be an integer >= {least}")
        return value
    return parse


def number(bound: float = 0.0, strict: bool = True):
    """The argparse type of a finite number > ``bound`` (``strict``), or >= it."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and (value > bound if strict else value >= bound)):
            raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number "
                                             f"{'>' if strict else '>='} {bound:g}")
        return value
    return parse


def sizes(text: str) -> list[int]:
    """Comma-separated chaff counts, ``1e3`` notation allowed."""
    values = [_integer(s) for s in text.split(",")]
    if None in values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated counts >= 1, e.g. 1e3,1e4")
    return values


def scenario(text: str) -> str:
    """A SCENARIO argument: a YAML path, or the name of a shipped scenario."""
    from taichi_chaff.errors import ConfigError
    from taichi_chaff.scenario.load import resolve_scenario

    try:
        return resolve_scenario(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def given(args: argparse.Namespace, *names: str) -> dict:
    """The options of ``names`` that the command line gave (not None), by name: the
    keyword arguments that override a library's defaults."""
    return {n: getattr(args, n) for n in names if getattr(args, n) is not None}


# ------------------------------------------------------------------ the shared option groups


def _command(sub, name: str, summary: str, *examples: str) -> argparse.ArgumentParser:
    """A command: ``summary`` in the list of commands and atop its help, ``examples`` below."""
    return sub.add_parser(name, help=summary, description=summary,
                          epilog="examples:\n" + "".join(f"  {e}\n" for e in examples))


def _scenario_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="?", type=scenario, help=SCENARIO)


def _set_option(p: argparse.ArgumentParser, help: str = SET) -> None:
    p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE", help=help)


def _no_progress(p: argparse.ArgumentParser, help: str = "no progress bar") -> None:
    p.add_argument("--no-progress", action="store_true", help=help)


def _out(p: argparse.ArgumentParser, help: str, default: str | None = None) -> None:
    p.add_argument("-o", "--out", default=default, help=help)


def _measured(p: argparse.ArgumentParser, help: str, required: bool = False) -> None:
    p.add_argument("--measured", required=required, help=help)


def _arch(p: argparse.ArgumentParser) -> None:
    p.add_argument("--arch", choices=["cpu", "cuda", "vulkan", "auto"], default="cpu",
                   help="Taichi backend (auto: the best one available)")


def _common(p: argparse.ArgumentParser) -> None:
    _arch(p)
    p.add_argument("--threads", type=count(1), default=None, help="CPU threads (default: all cores)")


def _dask(p: argparse.ArgumentParser) -> None:
    """Where the members of a sweep or a prediction run."""
    p.add_argument("--scheduler", help="tcp://host:port of an existing Dask scheduler")
    p.add_argument("--connect-timeout", type=number(), default=None, metavar="SECONDS",
                   help="give up on --scheduler if it does not answer within this time (default: 5.0)")
    p.add_argument("--workers", type=count(0), default=None,
                   help="LocalCluster workers (default: one per core; 0 = serial)")


# ------------------------------------------------------------------ the commands


def _run(r: argparse.ArgumentParser) -> None:
    _scenario_argument(r)
    _out(r, "run directory, new or empty (default: runs/<timestamp>)")
    r.add_argument("--seed", type=int, help="override the scenario seed")
    _set_option(r, "override one scenario value, e.g. aero.cp_arm=physical (repeatable)")
    _no_progress(r, "no progress bar (the table remains)")
    r.add_argument("--print-config", action="store_true",
                   help="print the resolved scenario (every default, described) as YAML and exit")
    _common(r)


def _render(rr: argparse.ArgumentParser) -> None:
    rr.add_argument("run_dir", help="run directory written by `taichi-chaff run`")
    rr.add_argument("--camera", help="only this camera (default: all)")
    _common(rr)


def _validate(v: argparse.ArgumentParser) -> None:
    _out(v, "the report (Markdown), also printed; default validation.md. With --plates "
            "a new or empty directory, default plates/")
    v.add_argument("--count", type=count(1), help="chaffs per validation run (not --plates) (default: 1000)")
    v.add_argument("--seeds", type=count(1),
                   help="seeds per scenario, mean +- std (not --plates) (default: 1)")
    _set_option(v, "override one value of both scenarios, e.g. aero.preset=physical "
                   "(repeatable; not --plates)")
    suite = v.add_mutually_exclusive_group()
    suite.add_argument("--plates", action="store_true",
                       help="instead, the single-plate suite against published experiments "
                            "(docs/plates.md): free fall in still air (flutter and tumble), a pinned "
                            "plate in a wind (autorotation) and a release at Ma 0.7, for each preset; "
                            "prints the summary and writes plates.json, summary.csv, summary.md and "
                            "free_fall.png, autorotation.png, release.png to -o (several minutes)")
    suite.add_argument("--parts", action="store_true",
                       help="instead, the parts of the cloud model against their laws (docs/plates.md): "
                            "one foil's relaxation (Lin, Letchford & Holmes 2006), the carrier's wake, "
                            "a packet's shedding; writes parts.json, summary.md, parts.png to -o")
    _common(v)


def _bench(b: argparse.ArgumentParser) -> None:
    b.add_argument("--sizes", type=sizes,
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
    b.add_argument("--duration", type=number(), dest="duration_s", metavar="S",
                   help="with --run: the simulated seconds to time, beyond the every-step "
                        "refreshes of the dense phase (up to the scenario's 2 s: the projection "
                        "is then the measured time)")
    b.add_argument("--steps", type=count(1), help="steps per timing of the step (default: 20)")
    b.add_argument("--numpy-max", type=count(0),
                   help="largest N timed with the NumPy reference (default: 100000)")
    _common(b)


def _sweep(sw: argparse.ArgumentParser) -> None:
    _scenario_argument(sw)
    sw.add_argument("--vary", action="append", default=[], metavar="KEY.PATH=V1,V2|LO:HI:N",
                    help="values of one scenario key: a list, or lo:hi:n for n even steps "
                         "(repeatable: the grid of all combinations)")
    sw.add_argument("--seeds", type=count(1), help="members per grid point (default: 1)")
    _set_option(sw, "override one scenario value before the varied ones (repeatable)")
    _dask(sw)
    _out(sw, "sweep directory (members/, sweep.nc); a stopped sweep resumes there", default="sweep")
    _no_progress(sw)
    _arch(sw)


def _predict(pr: argparse.ArgumentParser) -> None:
    _scenario_argument(pr)
    pr.add_argument("--members", type=count(2),
                    help="ensemble members, >= 2 (a Latin hypercube over the uncertain inputs); "
                         "below 20 the outer quantiles of the band are rough (default: 32)")
    _measured(pr, "CSV with t, x_len, y_len[, z_len] (s, m) to compare with the band")
    pr.add_argument("--measured-camera", metavar="NAME",
                    help="with --images: compare --measured with the extents measured in this "
                         "camera's rendered frames (as compare measured the footage), not the "
                         "cloud's")
    _set_option(pr)
    pr.add_argument("--images", action="store_true",
                    help="also band the extents compare measures in each camera's frames: renders "
                         "and segments every member's frames at the output times (about 0.2 s a "
                         "frame: a sled member with its two imagers takes about 1.5 times as long)")
    _dask(pr)
    _out(pr, "output directory (bands.csv, members.nc, bands.png, report.md); "
             "a stopped prediction resumes there", default="prediction")
    _no_progress(pr)
    _arch(pr)


def _calibrate(c: argparse.ArgumentParser) -> None:
    _scenario_argument(c)
    _measured(c, "CSV with t, x_len, y_len[, z_len] (s, m)", required=True)
    c.add_argument("--fit", action="append", required=True, metavar="KEY.PATH=LO:HI",
                   help="a fitted scenario value and its bounds (repeatable)")
    c.add_argument("--seeds", type=count(1), help="seeds averaged at every evaluation (default: 3)")
    c.add_argument("--starts", type=count(1), help="quasi-random starting points of the fit (default: 3)")
    c.add_argument("--holdout-after", type=number(strict=False), default=None, metavar="T",
                   help="fit the times up to T s only, and report the error of the later ones")
    _set_option(c)
    _out(c, "output directory (fitted_scenario.yaml, fit.csv, fit.json, report.md, fit.png)",
         default="calibration")
    _arch(c)


def _compare(cm: argparse.ArgumentParser) -> None:
    cm.add_argument("footage", help="video, folder of PNG/TIFF frames, or .npy stack")
    cm.add_argument("--camera", required=True, help="camera description YAML")
    cm.add_argument("--run", help="run directory to render through the same camera")
    cm.add_argument("--intensity", action="store_true",
                    help="require the radiant intensity (the camera YAML must give the detector gain)")
    _out(cm, "output directory (compare.csv, extents.png, montage.png, report.md)", default="compare")
    _arch(cm)


# Each command: what declares its options (None: it has none), its summary and its examples.
COMMANDS = {
    "run": (_run, (
        "simulate a scenario into a run directory",
        "taichi-chaff run                        # the sled into runs/<timestamp>/",
        "taichi-chaff run aircraft_0p8ma -o runs/aircraft",
        "taichi-chaff run my.yaml --set chaff.count=5000 --set 'cameras=[]'",
        "taichi-chaff run --print-config sled_0p7ma > my.yaml")),
    "render": (_render, (
        "re-render a finished run's camera frames from its snapshots",
        "taichi-chaff render runs/20250101-120000",
        "taichi-chaff render runs/20250101-120000 --camera imager_1")),
    "validate": (_validate, (
        "compare with the paper's tables (writes validation.md); with "
        "--plates, one plate with published experiments",
        "taichi-chaff validate --seeds 5",
        "taichi-chaff validate --count 200 -o quick.md   # a quick look",
        "taichi-chaff validate --set aero.preset=physical -o physical.md",
        "taichi-chaff validate --plates -o renders/plates",
        "taichi-chaff validate --parts -o renders/parts")),
    "bench": (_bench, (
        "chaff-steps (or, with --render, frames) per second, as JSON",
        "taichi-chaff bench --sizes 1e3,1e4 --steps 10 > bench.json",
        "taichi-chaff bench --grid --sizes 1e4,1e5",
        "taichi-chaff bench --render --sizes 1e3,1e5",
        "taichi-chaff bench --compile > compile.json")),
    "sweep": (_sweep, (
        "parameter grid / Monte Carlo ensemble on Dask",
        "taichi-chaff sweep --vary chaff.count=500,1000,2000 --seeds 4 -o sweep_count",
        "taichi-chaff sweep aircraft_0p8ma --vary aero.cx0=0.005:0.02:4 --workers 0",
        "taichi-chaff sweep --vary aero.cp_arm=physical,reversed --scheduler tcp://host:8786")),
    "predict": (_predict, (
        "prediction bands of the extents over the scenario's uncertainty:",
        "taichi-chaff predict --members 64 -o pred_sled",
        "taichi-chaff predict aircraft_0p8ma --members 16 --workers 0 --set 'cameras=[]'",
        "taichi-chaff predict --measured compare/compare.csv --scheduler tcp://host:8786")),
    "calibrate": (_calibrate, (
        "fit scenario parameters to measured extents",
        "taichi-chaff calibrate --measured compare/compare.csv "
        "--fit chaff.density_kg_m3=2000:9000",
        "taichi-chaff calibrate aircraft_0p8ma --measured flight.csv --fit aero.cx0=0:0.05 "
        "--holdout-after 1.0 -o cal")),
    "compare": (_compare, (
        "measure the cloud in test footage (and against a run)",
        "taichi-chaff compare footage.mp4 --camera imager.yaml",
        "taichi-chaff compare frames/ --camera imager.yaml --run runs/20250101-120000 -o cmp")),
    "scenarios": (None, (
        "list the shipped scenarios: name and description",
        "taichi-chaff scenarios", "taichi-chaff run aircraft_0p8ma")),
    "warmup": (_common, (
        "compile the default run's kernels into the kernel cache, once per machine, so that "
        "the first run starts at once",
        "taichi-chaff warmup")),
}


def build_parser() -> argparse.ArgumentParser:
    from taichi_chaff.version import __version__

    ap = _Parser(prog="taichi-chaff", description="Burning-chaff cloud simulator on Taichi.",
                 epilog="examples:\n"
                        "  taichi-chaff scenarios                    # the shipped scenarios\n"
                        "  taichi-chaff run aircraft_0p8ma           # one of them, by name\n"
                        "  taichi-chaff run my.yaml --set chaff.count=5000\n"
                        "  taichi-chaff -q bench --sizes 1e3,1e4 > bench.json\n"
                        "  taichi-chaff COMMAND --help               # a command's options\n"
                        "  python -m taichi_chaff ...                # the same, as a module")
    ap.set_defaults(quiet=False)
    ap.add_argument("--version", action="version", version=f"taichi-chaff {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, (declare, (summary, *examples)) in COMMANDS.items():
        p = _command(sub, name, summary, *examples)
        if declare is not None:
            declare(p)
    return ap
