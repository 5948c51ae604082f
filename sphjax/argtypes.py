"""Argument types shared by the command lines (``sphjax`` and ``sphjax bench``): a bad value is
argparse's usage error, exit code 2, naming the option."""
from __future__ import annotations

import argparse


def positive_int(text: str) -> int:
    """A whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is below 1")
    return value
