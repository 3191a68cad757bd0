"""Model selection arguments shared by sensitivity, frf and simulate."""

from __future__ import annotations

from ..errors import ParameterError
from .common import add_form_argument, add_modes_argument

__all__ = ["add_model_arguments", "model_from_args", "model_label"]


def add_model_arguments(parser, *, exact: bool = True) -> None:
    choices = ["dpm", "lpm", "exact"] if exact else ["dpm", "lpm"]
    parser.add_argument("--model", choices=choices, default="dpm",
                        help="distributed (DPM-n, default), lumped (LPM)"
                             + (", or the exact PDE solution (infinite modes)" if exact else ""))
    add_modes_argument(parser, default=4, help="modes of the DPM")
    add_form_argument(parser)


def model_from_args(sensor, args, *, points=()):
    """The CantileverModel the arguments name (not for --model exact)."""
    from ..models import build_model
    if args.model == "exact":
        raise ParameterError("--model exact has no state-space form; use it with "
                             "sensitivity or frf, or take --model dpm with many modes")
    return build_model(sensor, model=args.model, n_modes=args.modes, form=args.form,
                       points=points)


def model_label(args) -> str:
    """``DPM-4 (static-correction)``, ``LPM`` or ``exact``."""
    if args.model == "dpm":
        return f"DPM-{args.modes} ({args.form})"
    return args.model.upper() if args.model == "lpm" else "exact"
