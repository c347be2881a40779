"""The ``sledyne`` command line: one module per subcommand, each with ``register`` and ``run``.

Errors a user can fix (bad input, a bad deck) are printed as one clear message and exit with
status 2; they never show a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# Subcommand modules, in the order ``sledyne --help`` lists them.
COMMANDS = [
    "modes",
    "static",
    "schema",
    "profile",
    "ride",
    "calibrate",
    "system",
    "environment",
    "study",
    "report",
    "export",
    "view",
    "serve",
    "worker",
    "apikey",
    "psd",
    "srs",
    "vtu",
    "update",
]


class UserError(Exception):
    """A problem with the user's input, reported without a traceback."""


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser; with ``only`` a command name, just that command's module is imported, so a
    command does not pay for every other command's dependencies at start-up."""
    parser = argparse.ArgumentParser(
        prog="sledyne",
        description="Rocket-sled ride dynamics: modes, rough-rail rides, inertial loads, strain energy.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS if only not in COMMANDS else [only]:
        module = importlib.import_module(f"cli.{name}")
        module.register(sub)
    return parser


def _command_in(argv: list[str]) -> str | None:
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser(_command_in(argv)).parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except UserError as exc:
        print(f"sledyne {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
