"""Speed of the force estimators (PRC-400 preset, DPM-4, 1 MHz sampling).

Prints, per estimator: batch rate (``update_many`` on one long record) in
million samples per second, the streaming ``update()`` cost per call in
microseconds, ``update_many`` on 1000-sample chunks, and beside them the
same discrete filter run by ``scipy.signal.lfilter`` (its transfer functions,
one per input) and ``scipy.signal.dlsim`` (state space), in the same run.

    python benchmarks/bench_estimation.py [--samples N]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import scipy.signal

from piezocantilever import presets
from piezocantilever.estimation import NyquistWarning, make_estimator


def _best(fn, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=5_000_000)
    args = ap.parse_args(argv)
    n = args.samples
    sensor = presets.prc400()
    rng = np.random.default_rng(0)
    v = rng.normal(0, 1e-4, n)
    b = rng.normal(0, 1e-9, n)
    print(f"{n} samples, PRC-400, DPM-4, dt = 1 us")
    print(f"{'method':10s} {'states':>6s} {'batch Ms/s':>11s} {'update us':>10s} "
          f"{'chunks Ms/s':>12s} {'lfilter Ms/s':>13s} {'dlsim Ms/s':>11s}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NyquistWarning)
        ests = {m: make_estimator(m, sensor, dt=1e-6) for m in
                ("kalman", "inverse", "lpm", "paper", "offline")}
    acc = {}
    for name, est in ests.items():
        est.update_many(v[:100], b[:100])  # compile / load the cached kernel
        tb = _best(lambda: est.update_many(v, b), repeat=2)
        if name == "offline":
            print(f"{name:10s} {'':>6s} {n / tb / 1e6:11.2f} {'(whole record only)':>23s}")
            continue
        est.reset()
        m = 100_000
        vv, bb = v[:m].tolist(), b[:m].tolist()
        upd = est.update
        t0 = time.perf_counter()
        for k in range(m):
            upd(vv[k], bb[k])
        tu = (time.perf_counter() - t0) / m
        chunk = 1000
        def chunks():
            for k in range(0, n, chunk):
                est.update_many(v[k:k + chunk], b[k:k + chunk])
        tc = _best(chunks, repeat=1)
        dm = est.discrete_filter()
        if dm is None:
            print(f"{name:10s} {'-':>6s} {n / tb / 1e6:11.2f} {tu * 1e6:10.2f} "
                  f"{n / tc / 1e6:12.2f} {'(nonlinear)':>13s}")
            continue
        # the same filter by scipy: transfer function per input through lfilter, and dlsim
        tfs = [scipy.signal.ss2tf(dm.Ad, dm.Bd, dm.C[[0]], dm.D[[0]], input=i) for i in (0, 1)]
        def lf():
            return sum(scipy.signal.lfilter(num[0], den, u) for (num, den), u in zip(tfs, (v, b)))
        tl = _best(lf, repeat=2)
        md = min(n, 200_000)
        u2 = np.column_stack([v[:md], b[:md]])
        t0 = time.perf_counter()
        _, yd, _ = scipy.signal.dlsim((dm.Ad, dm.Bd, dm.C[[0]], dm.D[[0]], 1e-6), u2)
        td = (time.perf_counter() - t0) * n / md
        # accuracy against dlsim (plain state-space recursion) on the same samples
        est.reset()
        ours = est.update_many(v[:md], b[:md])
        yl = sum(scipy.signal.lfilter(num[0], den, u[:md]) for (num, den), u in zip(tfs, (v, b)))
        scale = np.max(np.abs(yd[:, 0]))
        acc[name] = (np.max(np.abs(ours - yd[:, 0])) / scale,
                     np.max(np.abs(yl - yd[:, 0])) / scale)
        print(f"{name:10s} {dm.Ad.shape[0]:6d} {n / tb / 1e6:11.2f} {tu * 1e6:10.2f} "
              f"{n / tc / 1e6:12.2f} {n / tl / 1e6:13.2f} {n / td / 1e6:11.2f}")
    for name, (ours, lf) in acc.items():
        print(f"max error vs dlsim, relative to its peak: {name}: ours {ours:.1e}, "
              f"lfilter {lf:.1e}")
    print("targets (issue 3): batch >= 5 Ms/s for DPM-4, update() < 5 us, update_many at "
          "batch speed")
    print("lfilter runs the filter's transfer functions (ss2tf; ill-conditioned at this order, "
          "timed only); dlsim is timed on 200 000 samples and scaled.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
