"""Approach, dwell and retract of a force curve (docs/theory.md section 13.6,
*Segments*).

A ``segment`` column given with the record takes precedence; without one
the segments come from the stage advance a (toward the sample) alone, the
end of the approach at the fitted turnaround (:func:`turnaround`, a
reversal seen through a first-order lag: docs/theory.md section 13.10); the
runs, the dwell and the record that does not come back (by more than
``RETURN_SHARE`` of its travel) follow section 13.6.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.ndimage

from .baseline import noise_level
from ..errors import IdentificationError

__all__ = ["Segments", "split_segments", "turnaround", "SEGMENT_NAMES"]

SEGMENT_NAMES = ("approach", "dwell", "retract")
# a record comes back (has a retract) when the stage recedes from its
# greatest advance by more than this share of its travel
RETURN_SHARE = 0.05


@dataclass(frozen=True)
class Segments:
    """Index ranges [start, stop) of the three segments (empty: start == stop)."""

    approach: tuple[int, int]
    dwell: tuple[int, int]
    retract: tuple[int, int]
    method: str  # "turnaround fit" or "segment column"
    turn: tuple | None = None  # (t_c, tau) of the fitted turnaround [samples]

    @property
    def has_dwell(self) -> bool:
        """A hold between approach and retract longer than a turnaround: a
        labelled dwell, or one of more than max(10, 2 % of the record) samples."""
        lo, hi = self.dwell
        if self.method == "segment column":
            return hi > lo
        return hi - lo > max(10, 0.02 * max(self.retract[1], self.approach[1]))

    def indices(self, name: str) -> np.ndarray:
        lo, hi = getattr(self, name)
        return np.arange(lo, hi)

    def labels(self, n: int) -> np.ndarray:
        """One word per sample, shape (n,)."""
        out = np.empty(n, dtype=object)
        for name in SEGMENT_NAMES:
            lo, hi = getattr(self, name)
            out[lo:hi] = name
        return out


def _lag_columns(t: np.ndarray, tc: np.ndarray, tau: np.ndarray):
    """The two ramp columns of the lagged turnaround for each row (tc[j], tau[j]),
    each of shape (k, m) (docs/theory.md section 13.10)."""
    s = np.maximum(t[None, :] - tc[:, None], 0.0)
    tau_ = tau[:, None]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        e = np.where(tau_ > 0, tau_ * -np.expm1(-s / np.where(tau_ > 0, tau_, 1.0)), 0.0)
    before = t[None, :] < tc[:, None]
    c1 = np.where(before, t[None, :] - tc[:, None], e)
    c2 = np.where(before, 0.0, s - e)
    return c1, c2


def _sse_grid(t: np.ndarray, y: np.ndarray, tc: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Residual sum of squares of the turnaround model at each (tc[j], tau[j]), shape (k,),
    and the coefficients (offset, approach speed, retract speed), shape (k, 3).

    The model is linear in its offset and the two ramp speeds; the normal
    equations of the k trials are solved in one batch.
    """
    c1, c2 = _lag_columns(t, tc, tau)
    m = t.size
    A = np.empty((tc.size, 3, 3))
    A[:, 0, 0] = m
    A[:, 0, 1] = A[:, 1, 0] = c1.sum(axis=1)
    A[:, 0, 2] = A[:, 2, 0] = c2.sum(axis=1)
    A[:, 1, 1] = np.einsum("ij,ij->i", c1, c1)
    A[:, 1, 2] = A[:, 2, 1] = np.einsum("ij,ij->i", c1, c2)
    A[:, 2, 2] = np.einsum("ij,ij->i", c2, c2)
    b = np.stack([np.full(tc.size, y.sum()), np.einsum("ij,j->i", c1, y),
                  np.einsum("ij,j->i", c2, y)], axis=1)
    A += np.eye(3) * 1e-12 * np.trace(A, axis1=1, axis2=2)[:, None, None]
    c = np.linalg.solve(A, b[..., None])[..., 0]
    return float(y @ y) - np.einsum("ij,ij->i", c, b), c


def turnaround(a: np.ndarray, i_peak: int, *, window: int,
               tc_max: int | None = None) -> tuple[float, float, float, float]:
    """(t_c, tau, v_a, v_r) of the lagged turnaround (docs/theory.md section 13.10) fitted
    to ``a[i_peak - window : i_peak + window + 1]``: t_c and tau in samples,
    the speeds in advance per sample; t_c at most ``tc_max`` (default
    ``i_peak``); the grids searched are docs/theory.md section 13.10.
    """
    n = a.size
    tc_max = i_peak if tc_max is None else int(tc_max)
    lo, hi = max(0, i_peak - window), min(n, max(i_peak, tc_max) + window + 1)
    t = np.arange(lo, hi, dtype=float) - lo
    y = np.asarray(a[lo:hi], float)
    y = y - y.mean()

    def search(c_tc, c_tau):
        TC, TAU = np.meshgrid(c_tc, c_tau, indexing="ij")
        TC, TAU = TC.ravel(), TAU.ravel()
        sse, coef = _sse_grid(t, y, TC, TAU)
        j = int(np.argmin(sse))
        return float(sse[j]), float(TC[j]), float(TAU[j]), coef[j]

    taus = np.concatenate([[0.0], np.geomspace(0.25, max(window, 1), 24)])
    best = search(np.arange(1.0, tc_max - lo + 1e-9, 1.0), taus)
    _, b_tc, b_tau, _ = best
    ratio = taus[2] / taus[1]
    fine_tau = np.unique(np.concatenate([[0.0], b_tau * np.geomspace(1 / ratio, ratio, 7)]))
    fine_tc = np.arange(max(1.0, b_tc - 1.0), min(tc_max - lo, b_tc + 1.0) + 1e-9, 0.25)
    cand = search(fine_tc, fine_tau)
    if cand[0] <= best[0]:
        best = cand
    return best[1] + lo, best[2], float(best[3][1]), float(best[3][2])


def _travel_median(v: np.ndarray) -> float:
    """The speed at which half the positive travel of velocities ``v`` is covered
    (0 when nothing moves forward)."""
    pos = np.sort(v[v > 0])
    if not pos.size:
        return 0.0
    cum = np.cumsum(pos)
    return float(pos[int(np.searchsorted(cum, 0.5 * cum[-1]))])


def _run(mask: np.ndarray, weight: np.ndarray, *, last: bool,
         share: float = 0.05) -> tuple[int, int] | None:
    """[start, stop) of the last (or first) run of True in ``mask`` whose total
    ``weight`` is at least ``share`` of the greatest run's: a modulation's
    swing or a creep covers little travel, a ramp or a staircase's step much."""
    if not mask.any():
        return None
    edges = np.diff(np.r_[0, mask.astype(np.int8), 0])
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    cum = np.r_[0.0, np.cumsum(np.where(mask, weight, 0.0))]
    travel = cum[stops] - cum[starts]
    big = np.flatnonzero(travel >= share * float(np.max(travel)))
    j = int(big[-1] if last else big[0])
    return int(starts[j]), int(stops[j])


def split_segments(advance: np.ndarray, labels: np.ndarray | None = None, *,
                   source: str = "record") -> Segments:
    """Split a curve of stage advance toward the sample [m] (n,) into approach,
    dwell and retract (docs/theory.md section 13.6), by the ``labels`` (approach / dwell
    / retract per sample) when given; ``source`` names the record in messages.
    """
    a = np.asarray(advance, float)
    n = a.size
    if labels is not None:
        # the runs of equal labels, found in one pass
        labels = np.asarray(labels)
        starts = np.flatnonzero(np.r_[True, labels[1:] != labels[:-1]]) if n else np.zeros(0, int)
        stops = np.r_[starts[1:], n]
        named = labels[starts]
        out = {}
        for name in SEGMENT_NAMES:
            runs = np.flatnonzero(named == name)
            if runs.size > 1:
                raise IdentificationError(f"{source}: the '{name}' rows of column 'segment' "
                                          f"are not contiguous (rows {starts[runs[0]] + 1} to "
                                          f"{stops[runs[-1]]} hold other labels too)")
            out[name] = (int(starts[runs[0]]), int(stops[runs[0]])) if runs.size else (0, 0)
        return Segments(method="segment column", **out)
    k = 5 if n >= 50 else 3
    s = scipy.ndimage.uniform_filter1d(a, k, mode="nearest")
    i_peak = int(np.argmax(s))
    edge = max(2, k)
    if i_peak < edge:  # it only recedes
        return Segments(approach=(0, 0), dwell=(0, 0), retract=(0, n), method="turnaround fit")
    # the ramp's speed and the end of its last run (docs/theory.md section
    # 13.6): the reversal, or the start of a hold at the top
    w = int(np.clip(n // 100, 5, 51))
    vel = scipy.ndimage.uniform_filter1d(np.diff(a), w, mode="nearest")
    v_a = _travel_median(vel[:i_peak])
    run = _run(vel[:i_peak] >= 0.75 * v_a, vel[:i_peak], last=True) if v_a > 0 else None
    j0 = run[1] if run is not None else i_peak
    if i_peak >= n - edge or float(np.max(s) - np.min(s[i_peak:])) <= max(
            5.0 * noise_level(a), RETURN_SHARE * float(np.ptp(s))):
        # it does not come back: an approach, and a hold at the top after the
        # ramp's last run (creep or modulations of a few per cent of the
        # travel), if one longer than a turnaround follows it
        end = n if run is None or n - j0 <= max(10, 0.02 * n) else j0
        return Segments(approach=(0, end), dwell=(end, n), retract=(n, n),
                        method="turnaround fit")
    # the window grows until it holds five lag times of the reversal
    window = 20
    while True:
        tc, tau, _, _ = turnaround(a, j0, window=window, tc_max=min(i_peak, j0 + w))
        if 5.0 * tau <= window or window >= n // 4:
            break
        window = min(2 * window, n // 4)
    app_end = min(n, int(np.ceil(tc)))  # the samples before the reversal
    # the retract's first run (section 13.6), once the reversal has settled
    # (three lag times)
    after = int(min(n - 1, np.ceil(tc + 3.0 * tau)))
    v_r = -_travel_median(-vel[after:])
    run = _run(vel[after:] <= 0.5 * v_r, -vel[after:], last=False) if v_r < 0 else None
    ret_start = min(n, max(app_end, after + (run[0] if run is not None else 0)))
    return Segments(approach=(0, app_end), dwell=(app_end, ret_start),
                    retract=(ret_start, n), method="turnaround fit", turn=(tc, tau))
