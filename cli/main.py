"""trailer-xval: where does the kinematic tractor-trailer model stop holding?

Subcommands: analyze (poles, transfer functions, Cardan roots), simulate (one model to
CSV), compare (the three models on one scenario, optionally to Rerun), sweep (physics
against the exact kinematic model over speed, and the limit speed), converge (one case at
refined time steps: Richardson extrapolation and the GCI), tyre (steady-state cornering:
the lateral law each engine simulates), tyres (the tyre presets and their sources), study
(grids, Monte Carlo draws and limit searches from a TOML file, resumable, on processes or
Dask), replay (a logged drive through the exact and dynamic models, and the effective
geometry fitted from it), rule (the limit as one rule over vehicles and tyres, fitted
leaving one vehicle out). Angles on the command line are in degrees; everything else is SI.
"""

from __future__ import annotations

import argparse
import os
import re
import sys

from campaigns.options import apply_vehicle
from cli import analyze, compare, converge, replay, rule, simulate, study, sweep, tyre, tyres
from cli.common import (
    DEPRECATED,
    PROG,
    apply_config,
    check_engine_options,
    reverse_defaults,
)
from kinematic.errors import InputError

__all__ = ["COMMANDS", "build_parser", "explicit_options", "main"]

_REAL = r"(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?"
_NEGATIVE_NUMBER = rf"^-{_REAL}(j|[-+]{_REAL}j)?$"

#: The subcommand modules, in the order of ``--help``: each has add_parser(sub) and run(a).
COMMANDS = (analyze, simulate, compare, sweep, tyre, tyres, converge, study, replay, rule)


class Parser(argparse.ArgumentParser):
    """argparse, but an error is one line on stderr and exit code 2 (no usage dump).

    Values such as ``-0.2+0.1j`` (a complex pole) are taken as values, not options.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(_NEGATIVE_NUMBER)

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The whole command line: one subparser per module of :data:`COMMANDS`."""
    p = Parser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in COMMANDS:
        command.add_parser(sub)
    return p


def explicit_options(argv: list[str]) -> set[str]:
    """The destinations of the options given in ``argv`` (defaults left out)."""
    parser = build_parser()
    stack = [parser]
    while stack:
        for action in stack.pop()._actions:
            if isinstance(action, argparse._SubParsersAction):
                stack.extend(action.choices.values())
            elif action.option_strings:
                action.default = argparse.SUPPRESS
    return set(vars(parser.parse_args(argv))) - {"command", "func", DEPRECATED}


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``trailer-xval``; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    for note in getattr(args, DEPRECATED, ()):  # one line per old spelling used
        print(f"{PROG} {args.command}: warning: {note}", file=sys.stderr)
    try:
        explicit = explicit_options(sys.argv[1:] if argv is None else argv)
        apply_config(args, explicit)
        apply_vehicle(args, explicit)
        reverse_defaults(args, explicit)
        check_engine_options(args)
        if getattr(args, "measured", None) is not None:
            args.speed_given = "speed" in explicit
        return int(args.func(args) or 0)
    except InputError as exc:  # bad input: one line; anything else is a bug (traceback)
        print(f"{PROG} {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a path the user gave cannot be written or read
        if isinstance(exc, BrokenPipeError):  # e.g. `trailer-xval compare | head`
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            return 1
        where = f": {exc.filename}" if exc.filename else ""
        print(f"{PROG} {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
