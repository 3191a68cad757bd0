"""Pieces every subcommand shares: the CONFIG argument, JSON output,
progress messages."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from ..parameters import Sensor

__all__ = ["add_config_argument", "load_sensor", "emit_json", "progress", "positive_int",
           "positive_float"]


def add_config_argument(parser: argparse.ArgumentParser) -> None:
    """``CONFIG`` (a TOML path) or ``--preset NAME`` in its place."""
    parser.add_argument("config", nargs="?", metavar="CONFIG",
                        help="TOML file describing the cantilever")
    parser.add_argument("--preset", choices=["prc400"],
                        help="a built-in cantilever instead of CONFIG (representative "
                             "values, not datasheet data)")


def load_sensor(args: argparse.Namespace) -> Sensor:
    """The Sensor named by ``args.config`` or ``args.preset`` (exactly one)."""
    from ..config import ConfigError, load_config, load_preset
    if (args.config is None) == (args.preset is None):
        raise ConfigError("give exactly one of CONFIG (a TOML file) or --preset NAME")
    return load_preset(args.preset) if args.preset else load_config(args.config)


def _default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, complex):
        return [o.real, o.imag]
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")


def emit_json(obj) -> None:
    """Print exactly one JSON object on stdout."""
    sys.stdout.write(json.dumps(obj, default=_default) + "\n")


def progress(message: str) -> None:
    """A progress line on stderr (stdout stays clean for --json)."""
    print(message, file=sys.stderr, flush=True)


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return v


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not np.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive finite number")
    return v
