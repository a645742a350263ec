"""``python -m cmn_taichi``: one subcommand per module in this package.

Each command module exposes ``register(subparsers)``, which adds its parser and sets
``func`` to a callable taking the parsed arguments and returning an exit status.
"""

from __future__ import annotations

import argparse
import sys

from cmn_taichi import __version__
from cmn_taichi.errors import CmnError


def build_parser() -> argparse.ArgumentParser:
    from cmn_taichi.cli import (
        dataset,
        evaluate,
        houses,
        maps,
        maps_import,
        navigate,
        predict,
        render,
        reproduce,
        train,
    )
    from cmn_taichi.cli.common import OneLineParser

    parser = OneLineParser(
        prog="python -m cmn_taichi",
        description="Coarse Map Navigator: robot navigation in unseen houses using coarse maps.",
    )
    parser.add_argument("--version", action="version", version=f"cmn_taichi {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    commands = (navigate, houses, maps, maps_import, render, dataset, train, predict, evaluate)
    for module in (*commands, reproduce):
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    from cmn_taichi.cli.common import join_negative_values

    parser = build_parser()
    argv = join_negative_values(sys.argv[1:] if argv is None else list(argv))
    if argv[:2] == ["maps", "import"]:  # a subcommand of maps, parsed on its own
        from cmn_taichi.cli.maps_import import NAME

        argv = [NAME, *argv[2:]]
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error already printed
        return exc.code if isinstance(exc.code, int) else 2
    try:
        return int(args.func(args) or 0)
    except CmnError as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)  # one line
        return 2
    except OSError as exc:  # what the checks before writing could not foresee: a full disk
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
