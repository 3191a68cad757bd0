"""The result of a force estimate over a whole record (:meth:`Estimator.estimate
<piezocantilever.estimation.base.Estimator.estimate>`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..results import Result
from .edges import Edges

__all__ = ["EstimationResult"]


@dataclass(frozen=True)
class EstimationResult(Result):
    """A force estimate over a whole record; arrays of shape (n_time,)."""

    t: np.ndarray  # sample instants [s]
    force: np.ndarray  # estimated tip force [N] along +w
    force_std: np.ndarray | None  # standard deviation of the estimate [N] (kalman only)
    method: str
    notes: tuple[str, ...] = ()  # the estimator's (stabilisation, band limit, model)
    metadata: dict = field(default_factory=dict)  # JSON-ready: model, modes, dt, poles, ...
    # the samples each end leaves unreliable and the delay (Estimator.edges); None: all count
    edges: Edges | None = None

    def valid(self) -> slice:
        """The samples between the edges (:attr:`edges`), possibly empty."""
        n = self.t.shape[0]
        return slice(0, n) if self.edges is None else self.edges.valid(n)

    def summary(self) -> dict:
        """The record's summary numbers, from the samples between the edges only:
        ``final_force_n`` (the last of them) at ``final_time_s``,
        ``mean_force_n``, the span ``valid_from_s`` .. ``valid_to_s`` [s], the
        ``edges`` and ``warnings`` (a record shorter than its edges has no
        summary numbers, and says so)."""
        k = self.valid()
        f, t = self.force[k], self.t[k]
        out = {"edges": None if self.edges is None else self.edges.to_dict(), "warnings": []}
        if f.size == 0 or not np.all(np.isfinite(f)):
            e = self.edges
            out.update(final_force_n=None, final_time_s=None, mean_force_n=None,
                       valid_from_s=None, valid_to_s=None)
            out["warnings"].append(
                f"{self.method}: no sample of the {self.t.shape[0]}-sample record lies "
                f"between the edges ({e.start_samples} at the start, {e.end_samples} at "
                "the end, where a transient from an unknown state exceeds "
                f"{e.tolerance:g}): no final or mean force is reported; use a longer record"
                if e is not None else f"{self.method}: the estimate is not finite")
            return out
        if k.stop < self.t.shape[0]:
            out["warnings"].append(
                f"{self.method}: the last {self.t.shape[0] - k.stop} samples carry the end "
                f"transient; the final force is the one at t = {t[-1]:.6g} s")
        out.update(final_force_n=float(f[-1]), final_time_s=float(t[-1]),
                   mean_force_n=float(np.mean(f)), valid_from_s=float(t[0]),
                   valid_to_s=float(t[-1]))
        return out

    def columns(self) -> dict[str, np.ndarray]:
        """``time``, ``force`` and (when present) ``force_std`` columns."""
        return {"time": self.t, "force": self.force,
                **({} if self.force_std is None else {"force_std": self.force_std})}

    def column_units(self) -> dict:
        return {"time": "s", "force": "N", "force_std": "N"}

    def to_dict(self) -> dict:
        """The method, its notes and metadata, the estimate's range [N] and
        :meth:`summary`, all over the samples between the edges."""
        f = self.force[self.valid()]
        f = f[np.isfinite(f)]
        return {"method": self.method, "n_samples": int(self.t.shape[0]),
                "force_min_n": float(f.min()) if f.size else None,
                "force_max_n": float(f.max()) if f.size else None,
                "force_std_n": (float(np.nanmedian(self.force_std))
                                if self.force_std is not None else None),
                "notes": list(self.notes), "metadata": self.metadata, **self.summary()}

    def plot(self, *, voltage=None, true_force=None, title: str | None = None):
        """The estimate against time (:func:`piezocantilever.plotting.plot_force_estimate`)."""
        from ..plotting import plot_force_estimate
        return plot_force_estimate(self, voltage=voltage, true_force=true_force, title=title)
