"""Command line of cassie_control: ``python -m cassie_control [--debug] <command> [options]``.

Commands are registered in ``COMMANDS`` as ``name: (module, help)``; a command module provides
``add_arguments(parser)`` and ``main(args) -> int`` (the exit status). Only the module of the
command being run is imported, so a broken or slow command does not affect the others.
To add a command (e.g. ``run``, ``trials``, ``bridge``), add one line to ``COMMANDS``.

Errors: bad input (an option, a settings file, a model, a joint map, a log) prints one line,
``error: <what is wrong, naming the file, field or option>``, and exits with status 2; a command
signals it by raising :class:`BadInput` (or one of the library's input errors, see
``INPUT_ERRORS``). Anything else is a bug: one ``error:`` line too, exit status 1. ``--debug``
(anywhere on the line) prints the traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import NoReturn, Sequence

COMMANDS: dict[str, tuple[str, str]] = {
    "crosscheck": ("cassie_control.crosscheck",
                   "compare the Rust dynamics with MuJoCo on random states (exit 1 on failure)"),
    "run": ("cassie_control.run", "run Cassie in MuJoCo under the Rust controller; prints a JSON line"),
    "speed-table": ("cassie_control.experiments",
                    "commanded vs achieved speed over the range, projection on/off; rewrites docs/experiments.md"),
    "bridge": ("cassie_control.bridge", "MuJoCo plays Cassie in real time for the robot binary over shm/udp (fault injection)"),
    "trials": ("cassie_control.trials", "seeded robustness trials of the projection under uncertainty; rewrites docs/experiments.md"),
    "plot": ("cassie_control.plots", "plot any controller log (Python run or robot binary) to a PNG, safety events marked"),
}

from .cli import EXIT_BAD_INPUT, BadInput, input_errors, finite_float, nonnegative_float, port, positive_float  # noqa: F401

class _Parser(argparse.ArgumentParser):
    """argparse, with usage errors as one ``error:`` line (exit 2) instead of usage + message."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"error: {self.prog.removeprefix('python -m ')}: {message} (see --help)\n")
        sys.exit(EXIT_BAD_INPUT)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; the options of ``command`` (only) are added by importing its module."""
    parser = _Parser(prog="python -m cassie_control",
                     description="cassie_control: Cassie running controller tools")
    parser.add_argument("--debug", action="store_true", help="print the traceback of an error")
    sub = parser.add_subparsers(dest="command", metavar="command", required=True, parser_class=_Parser)
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        if name == command:
            importlib.import_module(module).add_arguments(p)
    return parser


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split()) or type(e).__name__
    if isinstance(e, OSError) and e.filename is not None and str(e.filename) not in text:
        text = f"{e.filename}: {text}"
    return text


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    command = next((a for a in argv if not a.startswith("-")), None)
    try:
        args = build_parser(command).parse_args(argv)
        return int(importlib.import_module(args._module).main(args))
    except KeyboardInterrupt:
        if debug:
            raise
        sys.stderr.write("error: interrupted\n")
        return 130
    except Exception as e:  # noqa: BLE001 (the one place that turns errors into exit codes)
        if debug:
            raise
        bad = isinstance(e, input_errors()) or isinstance(e, (FileNotFoundError, IsADirectoryError, PermissionError))
        kind = "" if bad else f"{type(e).__name__}: "
        hint = "" if bad else " (a bug? run with --debug for the traceback)"
        sys.stderr.write(f"error: {kind}{_one_line(e)}{hint}\n")
        return EXIT_BAD_INPUT if bad else 1


if __name__ == "__main__":
    sys.exit(main())
