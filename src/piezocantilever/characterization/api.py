"""Front doors: arrays, a recorded voltage, a file (docs/theory.md section 13)."""

from __future__ import annotations

import numpy as np

from ..errors import IdentificationError
from .fit import identify_curve
from .options import FitOptions
from .reading import RawCurve, read_curves
from .records import Curve, prepare_curve
from .result import Identification

__all__ = ["identify_arrays", "identify_record", "identify_file"]


def identify_arrays(options: FitOptions, *, force, advance, cantilever_stiffness: float,
                    t=None, deflection=None, source: str = "arrays",
                    truth: dict | None = None) -> Identification:
    """Identify from a force record [N] and the stage advance [m], shape (n,).

    ``deflection`` [m], when given, is the tip deflection from a model
    (``dynamic``); otherwise w_L = (f - baseline) / k.
    """
    f = np.asarray(force, float)
    a = np.asarray(advance, float)
    if f.ndim != 1 or f.shape != a.shape:
        raise IdentificationError(f"force and advance must be 1-D of one length; got "
                                  f"{f.shape} and {a.shape}")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(a))):
        raise IdentificationError("force and advance must be finite (no NaN rows)")
    w = None if deflection is None else np.asarray(deflection, float)
    curve = Curve(source=source, force=f, advance=a, stiffness=float(cantilever_stiffness),
                  t=None if t is None else np.asarray(t, float), deflection=w,
                  deflection_kind="static" if w is None else "dynamic")
    return identify_curve(curve, options, truth=truth)


def identify_record(sensor, options: FitOptions, *, t, voltage, advance, deflection=None,
                    segment=None, source: str = "record", truth: dict | None = None,
                    force_estimate: str = "auto", base_sign="auto", force_sign: int = 1,
                    n_modes: int = 4) -> Identification:
    """The voltage route on arrays: time [s], bridge voltage [V] and the
    measured stage advance [m], shape (n,) (:mod:`~piezocantilever.characterization.records`)."""
    cols = {"time": np.asarray(t, float), "voltage": np.asarray(voltage, float),
            "base_position": np.asarray(advance, float)}
    if deflection is not None:
        cols["deflection"] = np.asarray(deflection, float)
    if segment is not None:
        cols["segment"] = np.asarray(segment, dtype=object)
    curve = prepare_curve(RawCurve(source=source, columns=cols), sensor,
                          force_estimate=force_estimate, base_sign=base_sign,
                          force_sign=force_sign, n_modes=n_modes)
    return identify_curve(curve, options, truth=truth)


def identify_file(path, sensor, options: FitOptions, *, units=None, force_estimate="auto",
                  base_sign="auto", force_sign: int = 1, spring_constant=None,
                  raise_on_failure: bool = True) -> Identification:
    """Identify the one curve of a file; a file of many curves is refused
    (use :func:`~.batch.identify_many`)."""
    raws = read_curves(path, units=units)
    if len(raws) != 1:
        raise IdentificationError(f"{raws[0].source.split(':')[0]} holds {len(raws)} curves; "
                                  f"identify them as a batch")
    curve = prepare_curve(raws[0], sensor, force_estimate=force_estimate,
                          base_sign=base_sign, force_sign=force_sign,
                          spring_constant=spring_constant)
    return identify_curve(curve, options, raise_on_failure=raise_on_failure)
