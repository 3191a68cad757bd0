"""Speed and accuracy of the force estimators against scipy on the same filter.

PRC-400 preset, estimators on DPM-4, 1 MHz sampling. The record is simulated
by an independent truth (DPM-12, static-correction form, run 10x finer than
the estimators sample, so its own hold error is negligible): a band-limited
force (sum of tones up to 10 kHz, 100 nN) and a base position (20 nm at
2 kHz), so the exact force of every sample is known.

Printed, in the same run, per estimator:

- ``batch Ms/s``: ``update_many`` on the whole record, million samples per
  second (best of ``--repeat``);
- ``lfilter Ms/s``: ``scipy.signal.lfilter`` of the same discrete filter's
  transfer functions (``ss2tf``, one per input, summed), and ``dlsim Ms/s``:
  ``scipy.signal.dlsim`` of its state space (timed on 200 000 samples and
  scaled); ``ours/lfilter`` is the speed ratio of the best times and
  ``(median)`` the median of the ratios of the interleaved pairs, which a
  shared machine's load disturbs less;
- ``chunks Ms/s``: ``update_many`` on 1000-sample chunks, and ``update us``:
  the streaming ``update()`` per call;
- accuracy: the RMS error of each result against the exact force, relative
  to the force's RMS, and the largest deviation of each from the filter's
  exact output (dlsim, the plain state-space recursion in float64),
  relative to its peak.

The observer path and the offline inversion are not one LTI filter: only
their batch rate and accuracy are printed.

    python benchmarks/bench_estimation.py [--samples N] [--repeat R] [--json out.json]
"""

from __future__ import annotations

import os

# one BLAS thread unless the caller says otherwise: on a small shared machine the
# threads of a 200-state factorisation fight the other processes more than they help
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.signal

from piezocantilever import presets
from piezocantilever.estimation import NyquistWarning, make_estimator
from piezocantilever.cli.warm_up import warm_up
from piezocantilever.models import dpm

DT = 1e-6
FINE = 10
METHODS = ("kalman", "inverse", "lpm", "observer", "offline")
LINEAR = ("kalman", "inverse", "lpm")


def record(sensor, n: int) -> dict:
    """The simulated record: exact force, voltage, base position (module docstring)."""
    rng = np.random.default_rng(0)
    tf = np.arange(n * FINE) * (DT / FINE)
    tones = [(rng.uniform(0.2, 1.0) * 25e-9, f, rng.uniform(0, 2 * np.pi))
             for f in (300.0, 1.1e3, 2.7e3, 5.3e3, 9.7e3)]
    w_b, a_b = 2 * np.pi * 2e3, 20e-9

    def force(t):
        return sum(a * np.sin(2 * np.pi * f * t + p) for a, f, p in tones)

    # the truth's inputs are held over each fine step: give them at the step's middle
    tm = tf + DT / FINE / 2
    y = dpm(sensor, 12, form="static-correction").simulate(
        tf, force=force(tm), base_acceleration=-w_b ** 2 * a_b * np.sin(w_b * tm))
    t = tf[::FINE]
    # the estimators hold the force over [t_k, t_k + dt): its mean is the force at the middle
    return {"t": t, "voltage": np.ascontiguousarray(y["voltage"][::FINE]),
            "base": a_b * np.sin(w_b * t), "force": force(t + DT / 2)}


def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _rms_rel(x, ref, skip: int, lag: int = 0) -> float:
    """RMS of x[k + lag] - ref[k] over the record less ``skip`` samples at each end,
    relative to the RMS of ref."""
    n = min(len(x), len(ref))
    e = x[skip + lag:n - skip + lag] - ref[skip:n - skip]
    return float(np.sqrt(np.mean(e ** 2)) / np.sqrt(np.mean(ref[skip:n - skip] ** 2)))


def _lag(x, ref, skip: int, most: int = 40) -> int:
    """The delay [samples] of x behind ref that minimises the RMS error: every causal
    estimator carries the all-pass phase of the sampled model's unstable zeros and the
    group delay of its band limit (docs/theory.md section 6.3), which no causal method
    removes; the error after it is what the method can be compared on."""
    return min(range(most), key=lambda k: _rms_rel(x, ref, skip, k))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", default="bench_estimation.json",
                    help="where to write the figures (default %(default)s)")
    a = ap.parse_args(argv)
    n = a.samples
    # the loops loaded (or compiled) first, so that no timing includes a compile
    warm_up()
    sensor = presets.prc400()
    rec = record(sensor, n)
    v, b, F = rec["voltage"], rec["base"], rec["force"]
    skip = 2000  # the start-up transient and the offline inversion's end
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NyquistWarning)  # modes 3-4 lie above 500 kHz
        ests = {m: make_estimator(m, sensor, dt=DT) for m in METHODS}
    print(f"{n} samples at 1 MHz, PRC-400; estimators on DPM-4, truth DPM-12 run {FINE}x finer; "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
    print(f"{'method':9s} {'states':>6s} {'batch Ms/s':>10s} {'lfilter Ms/s':>12s} "
          f"{'dlsim Ms/s':>10s} {'ours/lfilter':>12s} {'(median)':>8s} {'chunks Ms/s':>11s} "
          f"{'update us':>9s}")
    results = {"samples": n, "dt_s": DT, "truth": "DPM-12 static-correction", "methods": {}}
    for name, est in ests.items():
        r = results["methods"].setdefault(name, {})
        if name == "offline":
            est.invert(v[:100], b[:100])
            tb = _best(lambda: est.invert(v, b), max(1, a.repeat // 2))
            f = est.invert(v, b)
            r.update(batch_msps=n / tb / 1e6, lag_samples=0,
                     rms_error_rel=_rms_rel(f, F, skip))
            print(f"{name:9s} {'':>6s} {r['batch_msps']:10.2f}   (whole record, zero phase)")
            continue
        est.update_many(v[:100], b[:100])  # load the compiled loops
        out = np.empty(n)

        def ours():
            est.reset()
            est.update_many(v, b, out=out)

        dm = est.discrete_filter()
        if dm is not None:
            tfs = [scipy.signal.ss2tf(dm.Ad, dm.Bd, dm.C[[0]], dm.D[[0]], input=i)
                   for i in (0, 1)]

            def lf():
                return scipy.signal.lfilter(tfs[0][0][0], tfs[0][1], v) + \
                    scipy.signal.lfilter(tfs[1][0][0], tfs[1][1], b)

            tb = tl = np.inf
            pairs = []
            for _ in range(a.repeat):  # interleaved, so both see the same machine load
                t_ours, t_lf = _best(ours, 1), _best(lf, 1)
                tb, tl = min(tb, t_ours), min(tl, t_lf)
                pairs.append(t_lf / t_ours)
            md = min(n, 200_000)
            u2 = np.column_stack([v[:md], b[:md]])
            t0 = time.perf_counter()
            _, yd, _ = scipy.signal.dlsim((dm.Ad, dm.Bd, dm.C[[0]], dm.D[[0]], DT), u2)
            td = (time.perf_counter() - t0) * n / md
            est.reset()
            f = est.update_many(v, b)
            y_lf = lf()
            exact = yd[:, 0]
            peak = np.max(np.abs(exact))
            lag = _lag(f, F, skip)
            r.update(states=int(dm.Ad.shape[0]), form=("dense", "modal")[est.recursion.form],
                     batch_msps=n / tb / 1e6, lfilter_msps=n / tl / 1e6,
                     dlsim_msps=n / td / 1e6, ratio_to_lfilter=tl / tb,
                     ratio_to_lfilter_median_of_pairs=float(np.median(pairs)),
                     ratio_to_lfilter_pairs=pairs, lag_samples=lag,
                     rms_error_rel=_rms_rel(f, F, skip, lag),
                     lfilter_rms_error_rel=_rms_rel(y_lf, F, skip, lag),
                     dlsim_rms_error_rel=_rms_rel(exact, F[:md], skip, lag),
                     deviation_from_exact_filter=float(np.max(np.abs(f[:md] - exact)) / peak),
                     lfilter_deviation_from_exact_filter=float(
                         np.max(np.abs(y_lf[:md] - exact)) / peak))
        else:
            tb = _best(ours, a.repeat)
            est.reset()
            f = est.update_many(v, b)
            lag = _lag(f, F, skip)
            r.update(batch_msps=n / tb / 1e6, lag_samples=lag,
                     rms_error_rel=_rms_rel(f, F, skip, lag))
        est.reset()
        m = 100_000
        vv, bb = v[:m].tolist(), b[:m].tolist()
        upd = est.update
        t0 = time.perf_counter()
        for k in range(m):
            upd(vv[k], bb[k])
        r["update_us"] = (time.perf_counter() - t0) / m * 1e6
        chunk = 1000

        def chunks():
            est.reset()
            for k in range(0, n, chunk):
                est.update_many(v[k:k + chunk], b[k:k + chunk])
        r["chunks_msps"] = n / _best(chunks, 1) / 1e6
        if dm is not None:
            print(f"{name:9s} {r['states']:6d} {r['batch_msps']:10.2f} {r['lfilter_msps']:12.2f} "
                  f"{r['dlsim_msps']:10.2f} {r['ratio_to_lfilter']:12.2f} "
                  f"{r['ratio_to_lfilter_median_of_pairs']:8.2f} "
                  f"{r['chunks_msps']:11.2f} {r['update_us']:9.2f}")
        else:
            print(f"{name:9s} {'-':>6s} {r['batch_msps']:10.2f} {'(nonlinear)':>12s} {'':>10s} "
                  f"{'':>12s} {'':>8s} {r['chunks_msps']:11.2f} {r['update_us']:9.2f}")
    print("accuracy: RMS error against the exact force / force RMS after the estimator's "
          "delay (lag, samples), for ours, lfilter, dlsim; deviation from the exact filter "
          "output / its peak, for ours, lfilter")
    for name, r in results["methods"].items():
        if "lfilter_rms_error_rel" in r:
            print(f"  {name:9s} lag {r['lag_samples']:2d}  {r['rms_error_rel']:.3e} "
                  f"{r['lfilter_rms_error_rel']:.3e} {r['dlsim_rms_error_rel']:.3e} | "
                  f"{r['deviation_from_exact_filter']:.1e} "
                  f"{r['lfilter_deviation_from_exact_filter']:.1e}")
        else:
            print(f"  {name:9s} lag {r['lag_samples']:2d}  {r['rms_error_rel']:.3e}")
    print("target (issue 13): batch kalman and inverse at least as fast as lfilter of the same "
          "filter (ours/lfilter >= 1), with their accuracy")
    Path(a.json).write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
