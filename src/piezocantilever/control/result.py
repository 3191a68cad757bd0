"""The result of a closed-loop run and its tracking metrics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..results import Result
from .tracking import SETTLE_WINDOW_S, Tracking, assess_tracking, error_figures

__all__ = ["LoopResult", "SIGNAL_UNITS"]

# SI unit of every recorded signal (the columns of a LoopResult)
SIGNAL_UNITS = {"time": "s", "desired_force": "N", "true_force": "N",
                "estimated_force": "N", "base_position": "m", "base_measured": "m",
                "stage_command": "V", "tip_deflection": "m", "base_desired": "m",
                "voltage_measured": "V", "hysteresis": "m", "dropout": "",
                "indentation": "m", "velocity_estimate": "m/s",
                "acceleration_estimate": "m/s^2", "voltage": "V", "safe_hold": ""}


@dataclass(frozen=True)
class LoopResult(Result):
    """Every signal of one closed-loop run, sampled at the controller instants.

    ``t`` (n_steps,) [s]; ``signals`` name -> (n_steps,) array, the units in
    :data:`SIGNAL_UNITS` (``base_position`` is the true advance a,
    ``stage_command`` is held over the next period, ``dropout`` and
    ``safe_hold`` are 0/1, docs/theory.md section 14.3); ``events`` the counts
    of :class:`piezocantilever.kernels.loop.Events` (``diverged_step`` -1 when
    the run stayed finite); ``info`` the JSON-ready set-up, with the loop's
    wall and CPU time ``loop_seconds`` and ``loop_cpu_seconds``. How well
    the run tracked its demand: :meth:`tracking` (docs/theory.md section 21).
    """

    t: np.ndarray
    signals: dict
    events: dict
    info: dict

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns()[name]

    @property
    def saturated(self) -> bool:
        """True when the amplifier clipped or the stage hit a stop."""
        return self.events["voltage_limit_steps"] > 0 or self.events["travel_limit_substeps"] > 0

    @property
    def diverged(self) -> bool:
        return self.events["diverged_step"] >= 0

    def error(self) -> np.ndarray:
        """True minus desired force [N], shape (n_steps,)."""
        return self.signals["true_force"] - self.signals["desired_force"]

    def metrics(self, *, start: float = 0.0, band: float = 0.02,
                smoothing: float = 0.5e-3) -> dict:
        """Tracking figures of the TRUE force over t >= ``start`` [s]: RMS and
        peak error [N], RMS error over RMS demand, for a step the settling time
        (when the force averaged over ``smoothing`` [s] last left the band
        +-``band`` x step around the target; None if it never settled), the RMS
        rate of the command (effort and chatter) and its span [V]."""
        m = self.t >= start
        rms, peak, rel, _ = error_figures(self.error()[m], self.signals["desired_force"][m])
        u = self.signals["stage_command"][m]
        dt = float(self.t[1] - self.t[0]) if len(self.t) > 1 else 1.0
        return {"rms_error_n": rms, "max_error_n": peak, "rms_error_relative": rel,
                "settling_time_s": self._settling(band, smoothing),
                "command_rate_rms_v_per_s": float(np.sqrt(np.mean(np.diff(u) ** 2)) / dt)
                if u.size > 1 else 0.0,
                "command_range_v": float(np.ptp(u)) if u.size else 0.0,
                "metrics_start_s": float(start)}

    def _settling(self, band: float, smoothing: float):
        target = float(self.signals["desired_force"][-1])
        if self.info.get("trajectory_kind") != "step" or target == 0:
            return None
        t0 = self._demand_start()
        dt = float(self.t[1] - self.t[0])
        w = max(1, int(round(smoothing / dt)))
        sm = np.convolve(self.signals["true_force"], np.ones(w) / w, mode="same")
        valid = (self.t >= t0) & (self.t <= self.t[-1] - smoothing / 2)
        outside = valid & (np.abs(sm - target) > band * abs(target))
        if not valid.any():
            return None
        if not outside.any():
            return 0.0
        last = int(np.flatnonzero(outside)[-1])
        if last >= int(np.flatnonzero(valid)[-1]):
            return None
        return float(self.t[last + 1] - t0)

    def tracking(self, *, start: float | None = None,
                 settle: float = SETTLE_WINDOW_S) -> Tracking:
        """Tracking quality against the demand and its warnings
        (:func:`.tracking.assess_tracking`, docs/theory.md section 21): over
        t >= ``start`` [s], or when None after the settling window ``settle``
        [s] from the start of the run (from the step instant for a step)."""
        return assess_tracking(self.t, true_force=self.signals["true_force"],
                               desired_force=self.signals["desired_force"],
                               events=self.events, start=start, settle=settle,
                               demand_start=self._demand_start())

    @property
    def warnings(self) -> tuple[str, ...]:
        """The warnings of :meth:`tracking` with its default window (empty: the
        run tracked its demand within the documented limits)."""
        return self.tracking().warnings

    def _demand_start(self) -> float:
        if self.info.get("trajectory_kind") == "step":
            return float(self.info.get("step_time", 0.0))
        return 0.0

    def to_dict(self, *, start: float | None = None) -> dict:
        """JSON-ready: :meth:`metrics` over the tracking window of
        :meth:`tracking` (from ``start`` [s]; None: after the settling window),
        ``tracking`` (figures, thresholds, contact losses with their times),
        ``warnings``, ``saturated``, ``diverged``, the controller and estimator
        names, the event counts and the final true force."""
        tr = self.tracking(start=start)
        begin = tr.window_start_s if tr.window_steps else float(start or 0.0)
        out = self.metrics(start=begin)
        out.update({"saturated": self.saturated, "diverged": self.diverged,
                    "controller": self.info["controller"]["name"],
                    "estimator": self.info["estimator"], "events": dict(self.events),
                    "final_force_n": float(self.signals["true_force"][-1]),
                    "tracking": tr.to_dict(), "warnings": list(tr.warnings)})
        return out

    def columns(self) -> dict[str, np.ndarray]:
        """``time`` and every signal, each of shape (n_steps,), for CSV output."""
        return {"time": self.t, **self.signals}

    def column_units(self) -> dict[str, str]:
        """SI unit of each column of :meth:`columns`."""
        return {name: SIGNAL_UNITS.get(name, "") for name in self.columns()}

    def plot(self, **options):
        """Desired, true and estimated force, base motion and command (matplotlib)."""
        from ..plotting import plot_loop
        return plot_loop(self, **options)
