"""Command line of cassie_control: ``python -m cassie_control <command> [options]``.

Commands are registered in ``COMMANDS`` as ``name: (module, help)``; a command module provides
``add_arguments(parser)`` and ``main(args) -> int`` (the exit status). Only the module of the
command being run is imported, so a broken or slow command does not affect the others.
To add a command (e.g. ``run``, ``trials``, ``bridge``), add one line to ``COMMANDS``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

COMMANDS: dict[str, tuple[str, str]] = {
    "crosscheck": ("cassie_control.crosscheck",
                   "compare the Rust dynamics with MuJoCo on random states (exit 1 on failure)"),
    "run": ("cassie_control.run", "run Cassie in MuJoCo under the Rust controller; prints a JSON line"),
    "speed-table": ("cassie_control.experiments",
                    "commanded vs achieved speed over the range, projection on/off; rewrites docs/experiments.md"),
    "bridge": ("cassie_control.bridge", "MuJoCo plays Cassie in real time for the robot binary over shm/udp (fault injection)"),
    "trials": ("cassie_control.trials", "seeded robustness trials of the projection under uncertainty; rewrites docs/experiments.md"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; the options of ``command`` (only) are added by importing its module."""
    parser = argparse.ArgumentParser(prog="python -m cassie_control",
                                     description="cassie_control: Cassie running controller tools")
    sub = parser.add_subparsers(dest="command", metavar="command", required=True)
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        if name == command:
            importlib.import_module(module).add_arguments(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    args = build_parser(command).parse_args(argv)
    return int(importlib.import_module(args._module).main(args))


if __name__ == "__main__":
    sys.exit(main())
