"""Entry point of the ``piezocantilever`` command.

Each subcommand's module provides ``register(subparsers)``, which adds its
parser with ``func``, a function ``run(args) -> int``. The project's errors
(:class:`~piezocantilever.errors.PiezocantileverError`) and operating-system
refusals end the program with status 2 and a one-line message; anything
else is a bug and shows its traceback.
"""

from __future__ import annotations

import importlib
import sys

from ..errors import PiezocantileverError

__all__ = ["main", "build_parser", "COMMANDS"]

# module names in this package, in the order `--help` lists them
COMMANDS = ["info", "modes", "sensitivity", "frf", "simulate", "reproduce", "sweep",
            "estimate_force", "noise", "calibrate", "design", "loop", "characterize", "export",
            "warm_up"]


def build_parser(only: str | None = None):
    """The command's parser; with ``only`` (a module of :data:`COMMANDS`), with
    that subcommand alone, which spares importing the others."""
    from .common import Parser
    parser = Parser(prog="piezocantilever", allow_abbrev=False,
                    description="Distributed-parameter models, force estimation and force "
                                "control for piezoresistive microcantilever sensors.")
    from .. import __version__
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS if only is None else [only]:
        importlib.import_module(f"{__package__}.{name}").register(sub)
    return parser


def main(argv=None) -> int:
    """Run one command; returns the exit status (2 for input the command
    refuses, 130 when interrupted)."""
    from ..io.outputs import Terminated
    try:
        return _main(argv)
    except (KeyboardInterrupt, Terminated):  # while parsing or running
        print("interrupted; no output was written", file=sys.stderr)
        return 130


def _main(argv) -> int:
    from ..io.outputs import handle_termination
    from .common import one_line
    handle_termination()
    words = sys.argv[1:] if argv is None else list(argv)
    name = words[0].replace("-", "_") if words else None
    parser = build_parser(name if name in COMMANDS and "_" not in words[0] else None)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # a usage error (one line on stderr), --help or --version
        return exc.code if isinstance(exc.code, int) else 2
    if getattr(args, "json", False):
        from ..progress import set_enabled
        set_enabled(False)
    try:
        return int(args.func(args) or 0)
    except (PiezocantileverError, OSError, MemoryError) as exc:
        message = str(exc)
        if isinstance(exc, OSError):  # an operating-system refusal (permission, disk full...)
            where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
            message = f"{where}{exc.strerror or exc}"  # names the path
        elif isinstance(exc, MemoryError):
            message = "out of memory; ask for a shorter run or fewer modes"
        print(f"piezocantilever {args.command}: error: {one_line(message)}", file=sys.stderr)
        return 2
    except Exception:
        import traceback
        traceback.print_exc()
        print(f"piezocantilever {args.command}: internal error (a bug, not a problem with your "
              "input). Please report it with the command line and the traceback above.",
              file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
