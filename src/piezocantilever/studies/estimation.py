"""The force-estimation study: every estimator side by side on the PRC-400
preset (issue 3): a DPM-12 truth with base motion and sensor noise, five
100 nN forces, error, delay, settling and static-error metrics and the
offline method's noise floor. Set-up, metrics and their reasons:
docs/theory.md section 6.11.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from ..estimation import NyquistWarning, make_estimator
from ..models.plant import sensor_plant
from ..estimation.offline import noise_floor
from ..models import dpm
from ..presets import prc400
from ..readout.noise import bridge_johnson_density
from ..signals import parse_signal
from . import write_outputs

__all__ = ["run", "scenario", "METHOD_RUNS", "SIGNAL_NAMES", "metrics"]

DT = 1e-6
AMP = 100e-9
SIGNAL_NAMES = ("step", "ramp", "sine", "chirp", "pulse")
# (label, estimator name, options)
METHOD_RUNS = (
    ("observer", "observer", {}),
    ("inverse", "inverse", {}),
    ("kalman", "kalman", {}),
    ("kalman-irw", "kalman", {"force_model": "integrated-random-walk"}),
    ("lpm", "lpm", {}),
    ("offline", "offline", {}),
)
BASE = ((20e-9, 2e3), (2e-9, 25e3))  # (amplitude [m], frequency [Hz])
BASE_NOISE = 0.1e-9  # m rms
EDGE = 0.3e-3  # s excluded at each end from the metrics
N_TRUTH = 12


def forces(t: np.ndarray) -> dict[str, np.ndarray]:
    """The five test forces [N] on the samples ``t`` (n_time,)."""
    T = float(t[-1])
    t0 = 0.25 * T
    out = {
        "step": parse_signal(f"step:{AMP}:{t0}", duration=T, name="step")(t),
        "ramp": AMP * np.clip((t - t0) / (0.5 * T), 0.0, 1.0),
        "sine": parse_signal(f"sine:{AMP}:5e3", duration=T, name="sine")(t),
        "chirp": AMP * np.sin(np.pi * 50e3 * t ** 2 / T),
        "pulse": parse_signal(f"pulse:{AMP}:20e-6:{t0}", duration=T, name="pulse")(t),
    }
    return {k: np.asarray(v, float) for k, v in out.items()}


def base_motion(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """S [m] and S'' [m/s^2] of the study's base motion, each (n_time,)."""
    a, w = (np.array(v)[:, None] for v in zip(*BASE))
    w = 2 * math.pi * w
    return (a * (1 - np.cos(w * t))).sum(0), (a * w ** 2 * np.cos(w * t)).sum(0)


def scenario(sensor, n_samples: int, *, seed: int = 3) -> dict:
    """Truth and measurements: t, S, S'', measured S, and per signal the
    force, noise-free V and measured V (all (n_time,))."""
    t = np.arange(n_samples) * DT
    S, A = base_motion(t)
    rng = np.random.default_rng(seed)
    en = bridge_johnson_density(sensor)
    sv = en * math.sqrt(0.5 / DT)
    truth = dpm(sensor, N_TRUTH, form="static-correction")
    out = {"t": t, "S": S, "A": A, "en": en, "voltage_noise_rms": sv,
           "S_meas": S + rng.normal(0.0, BASE_NOISE, t.shape), "signals": {}}
    for name, F in forces(t).items():
        V = truth.simulate(t, force=F, base_acceleration=A)["voltage"]
        out["signals"][name] = {"force": F, "V": V, "V_meas": V + rng.normal(0.0, sv, t.shape)}
    return out


def _shifted(est: np.ndarray, truth: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray]:
    """est[k + d] and truth[k] where both exist."""
    n = truth.shape[0]
    return est[max(d, 0): n + min(d, 0)], truth[max(-d, 0): n - max(d, 0)]


def _delay(est: np.ndarray, truth: np.ndarray, max_lag: int) -> int:
    """Lag d (samples, >= -max_lag) maximising the correlation of est[k + d] with truth[k]."""
    def correlation(d: int) -> float:
        a, b = _shifted(est, truth, d)
        return float(np.dot(a - a.mean(), b - b.mean()))
    return max(range(-max_lag, max_lag + 1), key=correlation)


def metrics(t, est, truth, *, clean=None, signal: str = "", edge: float = EDGE) -> dict:
    """Error metrics of one estimate (docs/theory.md section 6.11); forces in N, times in s.

    Returns rms, peak, delay, rms after the delay, and for a step the
    settling time (from ``clean``, the noise-free estimate) and static error.
    """
    k0 = int(round(edge / DT))
    w = slice(k0, t.shape[0] - k0)
    e = est[w] - truth[w]
    out = {"rms_n": float(np.sqrt(np.mean(e ** 2))), "peak_n": float(np.max(np.abs(e)))}
    if signal == "step":
        i0 = int(np.argmax(truth > 0.5 * AMP))
        i1 = t.shape[0] - k0
        ref = clean if clean is not None else est
        bad = np.flatnonzero(np.abs(ref[i0:i1] - truth[i0:i1]) > 0.05 * AMP)
        out["settling_s"] = float(((bad[-1] + 1) if bad.size else 0) * DT)
        tail = est[int(0.7 * t.shape[0]):i1]
        out["static_error_relative"] = float(np.mean(tail) / AMP - 1)
        cross = np.flatnonzero(ref[i0:] >= 0.5 * AMP)
        out["delay_s"] = float(cross[0] * DT) if cross.size else float("nan")
        out["rms_delay_compensated_n"] = out["rms_n"]
    else:
        d = _delay(est[w], truth[w], 60)
        out["delay_s"] = float(d * DT)
        a, b = _shifted(est[w], truth[w], d)
        out["rms_delay_compensated_n"] = float(np.sqrt(np.mean((a - b) ** 2)))
    return out


def run(out_dir: Path, *, quick: bool = False, progress=print) -> dict:
    """Run the study into ``out_dir``; returns the summary (docs/theory.md section 6.11)."""
    sensor = prc400()
    n = 2500 if quick else 8000
    sc = scenario(sensor, n)
    t = sc["t"]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NyquistWarning)
        estimators = {label: make_estimator(name, sensor, dt=DT, **opts)
                      for label, name, opts in METHOD_RUNS}
    caught_msgs = sorted({str(w.message) for w in caught})
    results, traces = {}, {}
    for sig in SIGNAL_NAMES:
        d = sc["signals"][sig]
        results[sig], traces[sig] = {}, {}
        for label, est in estimators.items():
            f_hat = est.estimate(t, d["V_meas"], sc["S_meas"]).force
            clean = est.estimate(t, d["V"], sc["S"]).force if sig == "step" else None
            results[sig][label] = metrics(t, f_hat, d["force"], clean=clean, signal=sig)
            traces[sig][label] = f_hat
        progress(f"[estimation] {sig}: " + ", ".join(
            f"{lb} {m['rms_n'] * 1e9:.3g} nN" for lb, m in results[sig].items()))
    off = estimators["offline"]
    floor = noise_floor(sensor_plant(sensor, n_modes=N_TRUTH, base_input="position", dt=DT),
                        voltage_noise_density=sc["en"], base_noise_std=BASE_NOISE, dt=DT,
                        bandwidth_hz=off.info["bandwidth_hz"],
                        lowpass_order=off.info["lowpass_order"])
    ratio = results["chirp"]["offline"]["rms_n"] / floor
    write_outputs(out_dir, {"estimation_table.csv": _table(results)},
                  _figures(t, sc, traces, results))
    step = results["step"]
    targets = {
        **{f"{m}_static_error_below_half_percent": abs(step[m]["static_error_relative"]) < 0.005
           for m in ("kalman", "inverse")},
        **{f"{m}_step_settled_5_percent_within_100_us": step[m]["settling_s"] < 100e-6
           for m in ("kalman", "inverse")},
        "offline_chirp_within_1p5_times_noise_floor": ratio < 1.5,
    }
    observer_vs_inverse = {sig: results[sig]["observer"]["rms_delay_compensated_n"]
                        / results[sig]["inverse"]["rms_delay_compensated_n"]
                        for sig in SIGNAL_NAMES}
    assessment = (
        "observer (the paper's path): the same stabilised inverse as 'inverse', fed with the observer's V_o' "
        "(re-integrated against V_o) and S'' from two cascaded observers on the measured S; "
        "its delay-compensated RMS error is " + ", ".join(
            f"{sig} {r:.2f}x" for sig, r in observer_vs_inverse.items()) +
        " that of 'inverse'. With exact derivatives the two would coincide; the observers "
        "only add chattering (k1 dt^2 on V^), lag, and the noise of a twice-differentiated "
        "0.1 nm base position, and cannot remove the non-minimum-phase delay.")
    return {
        "observer_assessment": assessment,
        "observer_over_inverse_rms_delay_compensated": observer_vs_inverse,
        "sample_rate_hz": 1 / DT, "samples": int(n), "truth": f"DPM-{N_TRUTH} static-correction",
        "estimator_modes": 4, "voltage_noise_density_v_per_rthz": sc["en"],
        "voltage_noise_rms_v": sc["voltage_noise_rms"], "base_noise_rms_m": BASE_NOISE,
        "results": results, "offline_chirp_noise_floor_n": floor,
        "offline_chirp_ratio_to_floor": ratio,
        "lpm_static_error_relative": step["lpm"]["static_error_relative"], "targets": targets,
        "notes": {label: list(est.notes) for label, est in estimators.items()},
        "warnings": caught_msgs,
    }


def _table(results: dict) -> dict:
    """estimation_table.csv: one row per signal and method; forces in N, times
    in s (NaN: not defined)."""
    keys = ("rms_n", "peak_n", "delay_s", "rms_delay_compensated_n", "settling_s",
            "static_error_relative")
    rows = [(sig, label, m) for sig, per in results.items() for label, m in per.items()]
    return {"signal": [r[0] for r in rows], "method": [r[1] for r in rows],
            **{k: [r[2].get(k, np.nan) for r in rows] for k in keys}}


def _windows(t, sc) -> dict:
    """The samples each signal's panel shows: where the estimators differ."""
    n, k_edge = t.shape[0], int(round(EDGE / DT))
    out = {}
    for sig in SIGNAL_NAMES:
        F = sc["signals"][sig]["force"]
        if sig in ("step", "pulse"):
            i0 = int(np.argmax(F > 0.5 * AMP)) if sig == "step" else int(np.argmax(F > 0))
            out[sig] = slice(max(i0 - 50, 0), min(i0 + 250, n))
        elif sig == "chirp":  # the fastest part, where the causal estimators lag
            out[sig] = slice(n - k_edge - 200, n - k_edge)
        elif sig == "sine":
            out[sig] = slice(n // 2, n // 2 + 600)
        else:
            out[sig] = slice(k_edge, n - k_edge)
    return out


def _figures(t, sc, traces, results) -> dict:
    from ..plotting.estimation import plot_estimation_errors, plot_estimator_comparison
    record = f"DPM-{N_TRUTH}-sc"
    setup = (f"synthetic record of the {N_TRUTH}-mode model, {1e-6 / DT:g} MHz sampling, "
             "Johnson and base-sensor noise")
    return {"estimation_signals.png": plot_estimator_comparison(
        t, {sig: sc["signals"][sig]["force"] for sig in SIGNAL_NAMES}, traces,
        windows=_windows(t, sc), truth=record, estimator_model="DPM-4-sc",
        title=f"Force estimators on five test forces ({setup})"),
        "estimation_errors.png": plot_estimation_errors(
        {sig: {lb: results[sig][lb]["rms_n"] for lb, _, _ in METHOD_RUNS}
         for sig in SIGNAL_NAMES},
        title=f"rms estimation error, {EDGE * 1e3:g} ms left out at each end ({setup})",
        model=f"record: DPM-{N_TRUTH}, static-correction form; estimators on the DPM-4, "
              "static-correction form")}
