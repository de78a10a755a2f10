"""Argument types and shared options of the ``chaosfil`` command (one-line errors)."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        _say(f"error: {message} (see '{self.prog} --help')")
        raise SystemExit(2)


def _say(text: str) -> None:
    print("chaosfil: " + " ".join(str(text).split()), file=sys.stderr)


def _real_arg(text: str) -> float:
    """An option value that must be a finite real number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def _int_arg(text: str, minimum: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < minimum:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= {minimum}")
    return v


def _count_arg(text: str) -> int:
    """An option value that must be an integer >= 1."""
    return _int_arg(text, 1)


def _count_arg0(text: str) -> int:
    """An option value that must be an integer >= 0."""
    return _int_arg(text, 0)


def _scheduler_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the chunks on this Dask scheduler (e.g. tcp://host:8786); default: in "
        "this process",
    )
    p.add_argument(
        "--connect-timeout",
        type=_real_arg,
        default=10.0,
        metavar="SECONDS",
        help="give up connecting to --scheduler after this long (default 10)",
    )
