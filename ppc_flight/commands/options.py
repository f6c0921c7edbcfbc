"""Option converters shared by the subcommands: every numeric option is parsed, checked finite and
in range at parse time, and a bad value is one line naming the option, the value and the range::

    ppc-flight carhill: error: --steps = '1e9' must be an integer

Sizes whose bound depends on the machine (seeds, steps, spacings) are checked against the memory
after parsing, before any long work (:mod:`ppc_flight.util.memory`).
"""

from __future__ import annotations

import argparse
import math
import os
import re

from ppc_flight.util.procpool import MAX_WORKERS


def _range_text(lo, hi, lo_open: bool) -> str:
    left = "(" if lo_open or lo == -math.inf else "["
    right = "]" if hi is not None else ")"
    return f"{left}{lo:g}, {'inf' if hi is None else f'{hi:g}'}{right}"


def integer(name: str, lo: int = 1, hi: int | None = None):
    """``type=`` for an integer option in ``[lo, hi]`` (``hi`` None: unbounded here, the memory
    check bounds it later)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r} must be an integer") from None
        if value < lo or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(
                f"{name} = {value} is out of range: allowed {_range_text(lo, hi, False)}")
        return value
    return parse


def number(name: str, lo: float | None = None, hi: float | None = None, *, lo_open: bool = False):
    """``type=`` for a finite float option in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r} must be a number") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{name} = {text!r} must be a finite number")
        if lo is not None and (value < lo or (lo_open and value == lo)) or (
                hi is not None and value > hi):
            raise argparse.ArgumentTypeError(
                f"{name} = {value:g} is out of range: allowed "
                f"{_range_text(-math.inf if lo is None else lo, hi, lo_open)}")
        return value
    return parse


def workers(name: str):
    """``type=`` for a process count in ``[1, MAX_WORKERS]``."""
    return integer(name, 1, MAX_WORKERS)


def add_quiet(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def scheduler(text: str) -> str:
    """``type=`` of ``--scheduler``: 'local', tcp://HOST:PORT or an existing scheduler JSON file."""
    if text == "local" or re.fullmatch(r"tcp://[^\s:/]+:\d{1,5}", text):
        return text
    if text.endswith(".json"):
        if not os.path.isfile(text):
            raise argparse.ArgumentTypeError(f"--scheduler = {text!r}: no such scheduler file")
        return text
    raise argparse.ArgumentTypeError(f"--scheduler = {text!r}: give 'local', tcp://HOST:PORT or "
                                     "a scheduler file FILE.json")
