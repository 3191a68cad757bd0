"""The result of identifying one curve (docs/theory.md section 13)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..contact import ContactLaw
from ..io.jsonio import to_jsonable
from ..results import Result
from .options import FitOptions
from .records import Curve

__all__ = ["Identification", "failed", "units_for"]


@dataclass(frozen=True)
class Identification(Result):
    """One curve's identified law, or the reason it could not be identified.

    Attributes
    ----------
    model, status, segment : str
        The law; ``"ok"`` or ``"failed: reason"``; the segment fitted.
    values, uncertainties : dict of str -> float or None
        SI: ``reduced_modulus`` E* [Pa] and ``youngs_modulus`` E [Pa] (when
        nu is given), or ``stiffness`` [N/m] (and ``damping`` [N s/m]);
        ``contact_point`` x0 [m]; ``baseline_offset`` b0 [N],
        ``baseline_slope`` b1 [N/m].
    units : dict of str -> str
    quality : dict
        ``score`` in [0, 1], ``flags`` (list of str), and the figures behind them.
    fit_range_m, n_points : tuple of float, int
        Indentation range fitted (lo, hi) [m]; points fitted.
    indentation, force, fitted, residuals : ndarray, shape (n_points,)
        The fitted points: d = x - x0 [m], force less baseline [N], the law's
        force [N], measured minus fitted [N].
    curve : dict of str -> ndarray
        The whole record for figures: ``indentation`` [m] and ``force`` [N]
        (baseline removed), ``baseline`` [N] and ``segment`` labels, each
        shape (n,).
    info : dict
        How it was done: route, force estimate, contact method, baseline,
        base sign, source, position.
    truth, notes : dict, tuple of str
    """

    model: str
    status: str
    segment: str
    values: dict
    uncertainties: dict
    units: dict
    quality: dict
    fit_range_m: tuple
    n_points: int
    indentation: np.ndarray
    force: np.ndarray
    fitted: np.ndarray
    residuals: np.ndarray
    curve: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    truth: dict = field(default_factory=dict)
    notes: tuple = ()

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def source(self) -> str:
        return str(self.info.get("source", ""))

    def relative_errors(self) -> dict:
        """(identified - true) / true for each parameter with a true value."""
        return {k: (self.values[k] - v) / v for k, v in self.truth.items()
                if self.values.get(k) is not None and v}

    def title(self) -> str:
        if not self.ok:
            return f"{self.model}: {self.status}"
        parts = []
        for k in ("reduced_modulus", "youngs_modulus", "stiffness", "damping"):
            if self.values.get(k) is not None:
                u = self.uncertainties.get(k)
                parts.append(f"{k} {self.values[k]:.4g} +- {u:.2g} {self.units[k]}"
                             if u is not None else f"{k} {self.values[k]:.4g}")
        return f"{self.model}: " + ", ".join(parts)

    def to_dict(self) -> dict:
        """The JSON object of one curve (strict JSON: non-finite numbers become null;
        :func:`piezocantilever.io.document` adds the version)."""
        out = {"model": self.model, "status": self.status, "segment": self.segment,
               "values": self.values, "uncertainties": self.uncertainties,
               "units": dict(self.units), "quality": self.quality,
               "fit_range_m": list(self.fit_range_m), "n_points": int(self.n_points),
               "method": self.info, "notes": list(self.notes)}
        if self.source:
            out["source"] = self.source
        if self.truth:
            out["truth"] = self.truth
            out["relative_errors"] = self.relative_errors()
        return to_jsonable(out)

    def columns(self) -> dict:
        """The fitted points (fit.csv; the units in :meth:`column_units`)."""
        return {"indentation": self.indentation, "force": self.force, "fitted": self.fitted,
                "residual": self.residuals}

    def column_units(self) -> dict:
        return {"indentation": "m", "force": "N", "fitted": "N", "residual": "N"}

    def plot(self, **options):
        from ..plotting.characterization import plot_identification
        return plot_identification(self)


def units_for(model: str, law: ContactLaw | None, poisson) -> dict:
    """The SI unit of each reported value of ``model``."""
    u = {"contact_point": "m", "baseline_offset": "N", "baseline_slope": "N/m"}
    if model == "kelvin-voigt":
        u.update(stiffness="N/m", damping="N s/m")
    elif law.parameter == "stiffness":
        u["stiffness"] = "N/m"
    else:
        u["reduced_modulus"] = "Pa"
        if poisson is not None:
            u["youngs_modulus"] = "Pa"
    return u


def failed(opts: FitOptions, curve: Curve | None, reason: str, *, info=None,
           flags=(), notes=()) -> Identification:
    """The :class:`Identification` of a curve that gives no number, with the
    ``reason`` as its status (``"failed: reason"``) and its ``flags``."""
    law = None if opts.model == "kelvin-voigt" else opts.law()
    units = units_for(opts.model, law, opts.poisson)
    empty = np.zeros(0)
    return Identification(
        model=opts.model, status=f"failed: {reason}", segment=opts.segment,
        values={k: None for k in units}, uncertainties={k: None for k in units}, units=units,
        quality={"score": 0.0, "flags": list(flags)}, fit_range_m=(None, None), n_points=0,
        indentation=empty, force=empty, fitted=empty, residuals=empty,
        info=dict(info or {}, source=curve.source if curve else ""),
        notes=tuple(notes) + (tuple(curve.notes) if curve else ()))
