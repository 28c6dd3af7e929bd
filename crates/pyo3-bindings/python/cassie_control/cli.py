"""Shared pieces of the command line (``python -m cassie_control``): the bad-input exception
and the argparse types that validate options. In a module of its own because ``__main__`` runs
as ``__main__`` (a second copy of it would have a second ``BadInput`` class)."""

from __future__ import annotations

import argparse
import math

#: Exit status for bad input (as argparse's own usage errors).
EXIT_BAD_INPUT = 2


class BadInput(Exception):
    """Bad input from the user; the message names the file, field or option."""


def input_errors() -> tuple[type[BaseException], ...]:
    """Library exceptions that mean bad input (the extension's, when it loads)."""
    import json
    import tomllib
    errors: list[type[BaseException]] = [BadInput, tomllib.TOMLDecodeError, json.JSONDecodeError]
    try:
        from . import _native
        errors += [_native.SettingsError, _native.ModelError]
    except ImportError:  # the extension is not built: only the pure-Python commands work
        pass
    return tuple(errors)


# ------------------------------------------------------------------ argparse types (validation)
def positive_float(text: str) -> float:
    """A finite number > 0 (durations, rates)."""
    x = finite_float(text)
    if x <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return x


def nonnegative_float(text: str) -> float:
    """A finite number ≥ 0."""
    x = finite_float(text)
    if x < 0:
        raise argparse.ArgumentTypeError(f"must be ≥ 0, got {text}")
    return x


def finite_float(text: str) -> float:
    """A finite number (speeds, rates): rejects nan and ±inf."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return x


def port(text: str) -> int:
    """A TCP port 0..65535 (0: any free port)."""
    try:
        p = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= p <= 65535:
        raise argparse.ArgumentTypeError(f"port must be in 0..65535, got {p}")
    return p


