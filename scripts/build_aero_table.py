"""Write the default aerodynamic coefficient table, data/aero/default.csv.

The construction (from Table 1 of the paper) is in
taichi_chaff.physics.aero.build_default_table and documented in docs/aero_table.md;
its options are those of a scenario's aero section (the same names and defaults).
"""

import argparse
import pathlib
import typing

from pydantic import ValidationError

from taichi_chaff.physics.aero import build_default_table, write_table
from taichi_chaff.scenario.load import error_line
from taichi_chaff.scenario.schema import Aero

REPO_DEFAULT = pathlib.Path(__file__).resolve().parents[1] / "data" / "aero" / "default.csv"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", choices=("exp", "num"), default="exp",
                        help="Table 1 column to build from (default: exp, the wind-tunnel data)")
    for name in Aero.TABLE_OPTIONS:
        field = Aero.model_fields[name]
        choices = typing.get_args(field.annotation) or None
        parser.add_argument(f"--{name.replace('_', '-')}", dest=name, default=field.default,
                            choices=choices, type=None if choices else float,
                            help=f"{field.description} (default: {field.default})")
    parser.add_argument("--output", type=pathlib.Path, default=REPO_DEFAULT,
                        help="output CSV (default: data/aero/default.csv)")
    args = parser.parse_args()
    try:
        aero = Aero(**{name: getattr(args, name) for name in Aero.TABLE_OPTIONS})
    except ValidationError as err:
        parser.error(error_line(err))
    table = build_default_table(args.source, aero)
    write_table(table, args.output)
    print(f"wrote {args.output} ({table.cx.size} grid points)")


if __name__ == "__main__":
    main()
