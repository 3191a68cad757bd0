"""How well a closed-loop run tracked its demand, and when that figure is
valid (docs/theory.md section 21): :func:`assess_tracking` and its record
:class:`Tracking`, the TRUE force against the demand over a window after a
settling window, flagged (:attr:`Tracking.warnings`) beyond
:data:`MAX_RMS_RELATIVE` or :data:`MAX_PEAK_RELATIVE`, on a contact loss
while a force was asked (:class:`ContactLoss`), clipping, a stop, a
divergence, or a window shorter than :data:`MIN_WINDOW_STEPS` periods.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

__all__ = ["SETTLE_WINDOW_S", "MAX_RMS_RELATIVE", "MAX_PEAK_RELATIVE", "MIN_WINDOW_STEPS",
           "ContactLoss", "Tracking", "assess_tracking", "contact_losses", "error_figures"]

SETTLE_WINDOW_S = 10e-3  # s: the default settling window, from the start or the step
MAX_RMS_RELATIVE = 0.05  # relative RMS error above which tracking is poor
MAX_PEAK_RELATIVE = 0.20  # peak error over peak demand above which tracking is poor
MIN_WINDOW_STEPS = 50  # controller periods a tracking window must hold
MAX_LISTED_LOSSES = 100  # contact losses listed in a JSON summary (all are counted)


@dataclass(frozen=True)
class ContactLoss:
    """One loss of contact while a force was asked, seen at the controller
    instants: the tip's force fell to zero at ``start_s`` [s] and came back
    at ``end_s`` [s] (None when it never did before the end of the run)."""

    start_s: float
    end_s: float | None

    def to_dict(self) -> dict:
        return {"start_s": self.start_s, "end_s": self.end_s}


@dataclass(frozen=True)
class Tracking:
    """Tracking quality of one run over its window (module docstring).

    ``window_start_s`` [s] starts the window, which ends with the run;
    ``rms_error_relative`` and ``max_error_relative`` are None when the
    window is too short or the demand is zero there (the reason is in
    ``warnings``); ``contact_losses`` lists every loss of the run,
    ``losses_in_window`` counts those in the window.
    """

    window_start_s: float
    window_steps: int
    rms_error_n: float | None
    max_error_n: float | None
    rms_error_relative: float | None
    max_error_relative: float | None
    contact_losses: tuple[ContactLoss, ...]
    losses_in_window: int
    warnings: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """True when no warning was raised: the figures are valid and within the limits."""
        return not self.warnings

    def to_dict(self) -> dict:
        """JSON-ready: the figures, the thresholds, the first
        :data:`MAX_LISTED_LOSSES` contact losses and their total."""
        return {**{f.name: getattr(self, f.name) for f in fields(self)[:6]},
                "max_rms_error_relative": MAX_RMS_RELATIVE,
                "max_peak_error_relative": MAX_PEAK_RELATIVE,
                "contact_loss_count": len(self.contact_losses),
                "contact_losses_in_window": self.losses_in_window,
                "contact_losses": [c.to_dict() for c in
                                   self.contact_losses[:MAX_LISTED_LOSSES]],
                "ok": self.ok}


def contact_losses(t: np.ndarray, true_force: np.ndarray,
                   desired_force: np.ndarray) -> tuple[ContactLoss, ...]:
    """Every loss of contact at the controller instants: a step k where the
    force was > 0 at k - 1, is <= 0 at k and f_d[k] > 0; it ends at the
    next instant with a force > 0. Arrays of shape (n_steps,); NaN (after a
    divergence) counts as no contact."""
    with np.errstate(invalid="ignore"):
        touch = np.nan_to_num(true_force, nan=0.0) > 0.0
    starts = np.flatnonzero(touch[:-1] & ~touch[1:] & (desired_force[1:] > 0.0)) + 1
    regain = np.flatnonzero(~touch[:-1] & touch[1:]) + 1
    ends = np.searchsorted(regain, starts)

    def time(x) -> float:  # to 12 digits: k dt carries round-off in its last digits
        return float(f"{float(x):.12g}")
    return tuple(ContactLoss(start_s=time(t[k]),
                             end_s=time(t[regain[j]]) if j < regain.size else None)
                 for k, j in zip(starts, ends))


def error_figures(e: np.ndarray, fd: np.ndarray) -> tuple:
    """(rms, max, rms relative, max relative) of the error e against the
    demand fd [N]; a relative figure is None for a zero demand, all are
    0 or None for no samples."""
    if not e.size:
        return 0.0, 0.0, None, None
    rms = float(np.sqrt(np.mean(e ** 2)))
    peak = float(np.max(np.abs(e)))
    rms_fd = float(np.sqrt(np.mean(fd ** 2)))
    peak_fd = float(np.max(np.abs(fd)))
    return (rms, peak, rms / rms_fd if rms_fd > 0 else None,
            peak / peak_fd if peak_fd > 0 else None)


def _limit_warnings(rel_rms, rel_peak, w0: float) -> list[str]:
    if rel_rms is None:
        return [f"the demand is zero over the tracking window (t >= {w0:.4g} s): "
                "no relative error is defined"]
    out = []
    if rel_rms > MAX_RMS_RELATIVE:
        out.append(f"poor tracking: RMS error {100 * rel_rms:.3g} % of the RMS demand over "
                   f"t >= {w0:.4g} s, above the {100 * MAX_RMS_RELATIVE:g} % limit")
    if rel_peak is not None and rel_peak > MAX_PEAK_RELATIVE:
        out.append(f"poor tracking: peak error {100 * rel_peak:.3g} % of the peak demand over "
                   f"t >= {w0:.4g} s, above the {100 * MAX_PEAK_RELATIVE:g} % limit")
    return out


def _event_warnings(losses, w0: float, events: dict) -> list[str]:
    out = []
    late = [c for c in losses if c.start_s >= w0]
    if late:
        first = ", ".join(f"{c.start_s * 1e3:.4g} ms" for c in late[:5])
        more = f" ... ({len(late)} in all)" if len(late) > 5 else ""
        times = "time" if len(late) == 1 else "times"
        out.append(f"the tip lost contact {len(late)} {times} in the tracking window "
                   f"(t >= {w0:.4g} s) while a force was asked, at {first}{more}")
    for key, text in (("voltage_limit_steps", "the amplifier clipped the command on {} steps: "
                                              "the controller did not set the force there"),
                      ("travel_limit_substeps", "the stage hit a travel stop on {} plant "
                                                "sub-steps")):
        if events.get(key, 0) > 0:
            out.append(text.format(events[key]))
    if events.get("diverged_step", -1) >= 0:
        out.append(f"the run diverged at step {events['diverged_step']}; the signals after "
                   "it are NaN")
    return out


def assess_tracking(t: np.ndarray, *, true_force: np.ndarray, desired_force: np.ndarray,
                    events: dict, start: float | None = None, demand_start: float = 0.0,
                    settle: float = SETTLE_WINDOW_S) -> Tracking:
    """Tracking figures and warnings of one run (module docstring; theory 21).

    Parameters
    ----------
    t, true_force, desired_force : ndarray, shape (n_steps,)
        Controller instants [s], true and desired force [N].
    events : dict
        The run's event counts (:attr:`LoopResult.events`).
    start : float, optional
        Start of the tracking window [s]; None: ``demand_start + settle``
        after the first instant.
    demand_start, settle : float
        When the demand starts [s] (a step's instant, else 0) and the
        settling window [s] (default :data:`SETTLE_WINDOW_S`).
    """
    w0 = float(start) if start is not None else float(t[0] + demand_start + settle)
    m = (t >= w0) & np.isfinite(true_force)
    n = int(m.sum())
    losses = contact_losses(t, true_force, desired_force)
    n_in = sum(1 for c in losses if c.start_s >= w0)
    warns = _event_warnings(losses, w0, events)
    if n < MIN_WINDOW_STEPS:
        warns.insert(0, f"tracking not determined: the window t >= {w0:.4g} s holds {n} "
                        f"controller periods, fewer than {MIN_WINDOW_STEPS} (run longer, or "
                        "start the window earlier)")
        return Tracking(w0, n, None, None, None, None, losses, n_in, tuple(warns))
    rms, peak, rel_rms, rel_peak = error_figures(true_force[m] - desired_force[m],
                                                 desired_force[m])
    warns = _limit_warnings(rel_rms, rel_peak, w0) + warns
    return Tracking(w0, n, rms, peak, rel_rms, rel_peak, losses, n_in, tuple(warns))
