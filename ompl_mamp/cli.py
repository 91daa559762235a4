"""The `ompl-mamp` command. Each subcommand lives in ompl_mamp/commands/<name>.py and
exposes ``register(subparsers)``, which adds its parser and sets ``func(args) -> int``."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from ompl_mamp.errors import UserError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ompl-mamp", description="Multi-agent motion planning for tractor-trailers.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    import ompl_mamp.commands as commands

    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):  # helpers shared by the commands
            continue
        importlib.import_module(f"ompl_mamp.commands.{info.name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    import matplotlib

    matplotlib.use("Agg")
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UserError as err:
        for problem in err.problems:
            print(f"ompl-mamp {args.command}: error: {str(problem).lstrip(': ')}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ompl-mamp: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
