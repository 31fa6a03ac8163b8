"""The ``closeranks`` command line: the parser and the entry point.

Every command prints a human summary, or one JSON object with ``--json``. Exit status:
0 done; 1 a property required with ``--require`` does not hold; 2 bad input or usage,
with a one-line message on stderr.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import NoReturn, Protocol

from .._core import __version__
from ..constructions.delaunay import DELAUNAY_METHODS
from ..errors import FormationError
from ..io.reading import MAX_FILE_SIZE
from ..simulation import MAX_STEPS
from .commands import (
    GENERATORS,
    UsageError,
    cmd_check,
    cmd_demo,
    cmd_generate,
    cmd_plot,
    cmd_simulate,
    input_size,
    method_name,
)
from .operations import add_commands
from .robustness import add_command as add_robustness_command
from .stiffen import add_command as add_stiffen_command

__all__ = ["main", "build_parser"]


class _Subcommand(Protocol):
    """How the per-command builders below add their subparser."""

    def __call__(
        self, name: str, help: str, aliases: Sequence[str] = (), reads: bool = True
    ) -> argparse.ArgumentParser: ...


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, no usage dump
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``closeranks`` (commands from :mod:`.commands`)."""
    p = _Parser(
        prog="closeranks", description="Keep multi-vehicle formations rigid: check, lose vehicles and close ranks."
    )
    p.add_argument("--version", action="store_true", help="print the version and exit")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)

    def command(name: str, help: str, aliases: Sequence[str] = (), reads: bool = True) -> argparse.ArgumentParser:
        """A subcommand with ``--json`` (and ``--max-input-size`` when it reads a file)."""
        c = sub.add_parser(name, help=help, description=help, aliases=list(aliases))
        c.add_argument("--json", action="store_true", help="print one JSON object instead of text")
        if reads:
            c.add_argument(
                "--max-input-size",
                type=input_size,
                default=MAX_FILE_SIZE,
                metavar="SIZE",
                help="refuse a formation file longer than this (bytes, or K/M/G; default 1G)",
            )
        return c

    _add_demo(command)
    _add_generate(command)
    _add_check(command)
    add_commands(command)
    _add_plot(command)
    _add_simulate(command)
    add_robustness_command(command)
    add_stiffen_command(command)
    return p


def _add_demo(command: _Subcommand) -> None:
    """``closeranks demo`` and its arguments."""
    c = command(
        "demo", "the main job on a built-in example: build, lose vehicles, close ranks, verify, report", reads=False
    )
    c.add_argument("-o", "--output", default="closeranks-demo", help="report folder (default ./closeranks-demo)")
    c.set_defaults(func=cmd_demo)


def _add_generate(command: _Subcommand) -> None:
    """``closeranks generate`` and its arguments."""
    c = command("generate", "generate a new formation", reads=False)
    c.add_argument("--dim", type=int, choices=(2, 3), default=2)
    c.add_argument("--n", type=int, required=True, help="number of vehicles")
    c.add_argument(
        "--method",
        type=method_name,
        choices=list(GENERATORS),
        default="henneberg",
        help="henneberg (default) or a Delaunay kind",
    )
    c.add_argument("--seed", type=int, default=None)
    c.add_argument(
        "--delaunay-method",
        choices=DELAUNAY_METHODS,
        default=None,
        help="minimal-delaunay-edge: greedy (minimum total length, default), incremental (the paper's "
        "construction) or conditioned (well conditioned at the positions)",
    )
    c.add_argument(
        "--split-probability",
        type=float,
        default=None,
        help="Henneberg: probability of a link split (default 0; 0.3 with --nearest or --uniform)",
    )
    c.add_argument(
        "--uniform", action="store_true", help="Henneberg: uniform random choices instead of nearest vehicles"
    )
    c.add_argument(
        "--nearest",
        action="store_true",
        help="Henneberg: link to the nearest vehicles as they come (the construction before the "
        "well-conditioned default; nearly flexible at 1,000 vehicles)",
    )
    c.add_argument(
        "--directed",
        action="store_true",
        help="a persistent directed formation: each link gets the vehicle that maintains it (Formation.orient)",
    )
    c.add_argument("-o", "--output", default=None, help="formation file to write (default: print it)")
    c.set_defaults(func=cmd_generate)


def _add_check(command: _Subcommand) -> None:
    """``closeranks check`` and its arguments."""
    c = command("check", "rigidity of a formation file", reads=True)
    c.add_argument("file")
    c.add_argument(
        "--at-positions", action="store_true", help="also infinitesimal rigidity and margin at the positions"
    )
    c.add_argument(
        "--require",
        choices=("rigid", "isostatic", "inf-rigid", "globally-rigid", "persistent"),
        help="exit 1 unless this holds",
    )
    c.set_defaults(func=cmd_check)


def _add_plot(command: _Subcommand) -> None:
    """``closeranks plot`` and its arguments."""
    c = command(
        "plot", "a picture of a formation (PNG or SVG by suffix); with --before, what a repair changed", reads=True
    )
    c.add_argument("file")
    c.add_argument("-o", "--output", default=None, help="picture file, .png or .svg (default: FILE with .png)")
    c.add_argument(
        "--before", default=None, metavar="FILE", help="the formation before: lost vehicles, new links shown"
    )
    c.add_argument("--title", default=None)
    labels = c.add_mutually_exclusive_group()
    labels.add_argument("--labels", action="store_true", help="always label vehicles (default: up to 60)")
    labels.add_argument("--no-labels", action="store_true", help="never label vehicles")
    c.set_defaults(func=cmd_plot)


def _add_simulate(command: _Subcommand) -> None:
    """``closeranks simulate`` and its arguments."""
    c = command(
        "simulate",
        "formation control with vehicle losses, with and without closing ranks: plots, animation",
        reads=True,
    )
    c.add_argument("file")
    c.add_argument(
        "--lose",
        action="extend",
        nargs="+",
        required=True,
        metavar="ID@T",
        help="vehicle ID is lost at time T (repeatable)",
    )
    c.add_argument("-o", "--output", default="closeranks-sim", help="output folder (default ./closeranks-sim)")
    c.add_argument("--duration", type=float, default=60.0, help="simulated time (default 60)")
    c.add_argument("--dt", type=float, default=None, help="integration step (default: stable step from the links)")
    c.add_argument("--noise", type=float, default=0.0, help="measurement noise std on relative positions")
    c.add_argument(
        "--disturbance",
        type=float,
        default=None,
        help="std of each vehicle's constant random disturbance velocity; default 1%% of the median "
        "link length, unlike closeranks.simulate's 0: the runs with and without closing ranks "
        "differ only when something pushes the vehicles",
    )
    c.add_argument("--velocity", default=None, metavar="VX,VY[,VZ]", help="velocity of the whole formation")
    c.add_argument("--perturb", type=float, default=0.0, help="std of a random offset of the start positions")
    c.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    c.add_argument("--frames", type=int, default=60, help="animation frames (default 60)")
    c.add_argument(
        "--max-steps",
        type=int,
        default=MAX_STEPS,
        metavar="N",
        help=f"refuse a run of more integration steps than this (duration / dt; default {MAX_STEPS:,})",
    )
    c.add_argument("--no-animation", action="store_true", help="skip the GIF/MP4")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")
    c.set_defaults(func=cmd_simulate)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``closeranks`` command; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.version:
            print(f"closeranks {__version__}")
            return 0
        if args.command is None:
            raise UsageError("closeranks: missing command (try closeranks --help)")
        return args.func(args)
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except FormationError as exc:
        print(f"closeranks: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"closeranks: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("closeranks: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print("closeranks: error: not enough memory for this input", file=sys.stderr)
        return 2
    except RecursionError:
        print("closeranks: error: the input is nested too deeply", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug of ours: still one line, no traceback (CLOSERANKS_DEBUG=1 shows it)
        if os.environ.get("CLOSERANKS_DEBUG"):
            raise
        print(f"closeranks: internal error: {type(exc).__name__}: {exc} (please report it)", file=sys.stderr)
        return 2
