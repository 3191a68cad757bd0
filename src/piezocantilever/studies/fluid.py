"""Fluid study: the PRC-400-like lever in vacuum, air and water (modes, the
exact and DPM responses, the comparison with piezoD, a force step estimated
by filters designed for water and vacuum, self-heating profiles); what each
part computes and why: docs/theory.md section 16.8.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from .. import presets
from ..beam.fluid import Fluid, air, fluid_modes, water
from ..models import dpm, exact_frequency_response
from ..readout.thermal import self_heating
from . import write_outputs

__all__ = ["fluid_media", "run", "piezod_resonance", "kalman_step"]

TEMPERATURE = 300.0  # K, of the named media
STEP_N = 10e-9  # the force step [N]
STEP_DT = 1e-6  # sample time of the step record [s]
STEP_AT = 0.2e-3  # time of the step [s]
WINDOW = (0.3e-3, 0.6e-3)  # where the estimates' errors are taken, after the step [s]
N_MODEL = 8  # modes of the fluid-loaded DPM compared with the exact response


def fluid_media() -> dict:
    """The three media of the study, at :data:`TEMPERATURE`."""
    return {"vacuum": Fluid(), "air": air(TEMPERATURE), "water": water(TEMPERATURE)}


def _modes_and_response(sensor, n_freq: int) -> tuple[dict, np.ndarray, dict]:
    fm = fluid_modes(sensor, 2)
    fr = float(fm.fluid_frequency_hz[0])
    band = np.geomspace(0.2 * fr, 2 * fr, n_freq)
    exact = exact_frequency_response(sensor, band,
                                     loss_factor=1.0 / float(fm.intrinsic_quality_factor[0]))
    model = dpm(sensor, N_MODEL, form="static-correction").frequency_response(band)
    ratio = model / exact
    summary = {"vacuum_frequency_hz": fm.frequency_hz.tolist(),
               "fluid_frequency_hz": fm.fluid_frequency_hz.tolist(),
               "quality_factor": fm.quality_factor.tolist(),
               "dpm8_max_magnitude_error": float(np.max(np.abs(np.abs(ratio) - 1))),
               "dpm8_max_phase_error_deg": float(np.max(np.abs(np.degrees(np.angle(ratio)))))}
    return summary, band, {"exact": exact, f"DPM-{N_MODEL}": model}


def piezod_resonance(sensor, medium: str) -> dict | None:
    """piezoD's first resonance and Q in ``medium`` on ``sensor``'s geometry, and
    ours with piezoD's fluid values; None when piezod cannot be imported."""
    try:
        from piezod.cantilever_epitaxy import CantileverEpitaxy
    except ImportError:
        return None
    c = sensor.cantilever
    pd = CantileverEpitaxy(freq_min=1.0, freq_max=1e3, l=c.length, w=c.width, t=c.thickness,
                           l_pr_ratio=sensor.piezoresistor.end / c.length,
                           v_bridge=sensor.bridge.bias, doping_type="boron",
                           dopant_concentration=1e19, t_pr_ratio=0.1)
    pd.fluid = medium
    f_pd, q_pd = pd.omega_damped_hz_and_Q()
    same = sensor.with_material(youngs_modulus=pd.modulus(), density=pd.rho_si)
    if medium != "vacuum":
        rho, eta = pd.lookupFluidProperties()
        same = same.with_fluid(Fluid(name=medium, density=rho, viscosity=eta))
    fm = fluid_modes(same.with_damping(1e12), 1)
    return {"piezod_frequency_hz": float(f_pd), "piezod_quality_factor": float(q_pd),
            "frequency_hz": float(fm.fluid_frequency_hz[0]),
            "quality_factor": float(fm.quality_factor[0]),
            "frequency_ratio": float(fm.fluid_frequency_hz[0] / f_pd),
            "quality_factor_ratio": float(fm.quality_factor[0] / q_pd)
            if medium != "vacuum" else None}


def kalman_step(sensor_vacuum, sensor_fluid, *, duration: float = 1.2e-3) -> dict:
    """A step simulated in the fluid, estimated by Kalman filters designed for the
    fluid and for vacuum: the record and each design's errors over :data:`WINDOW` after it."""
    from ..estimation.kalman import KalmanEstimator
    t = np.arange(0.0, duration, STEP_DT)
    f = STEP_N * (t >= STEP_AT)
    v = dpm(sensor_fluid, 10, form="static-correction").simulate(t, force=f)["voltage"]
    window = (t > STEP_AT + WINDOW[0]) & (t < STEP_AT + WINDOW[1])
    out = {"t": t, "force": f, "estimates": {}, "errors": {}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # modes above Nyquist are expected here
        for label, design in (("designed for water", sensor_fluid),
                              ("designed for vacuum", sensor_vacuum)):
            est = KalmanEstimator(design, dt=STEP_DT, n_modes=4, base_input="acceleration",
                                  bandwidth_hz=20e3)
            fh = est.estimate(t=t, voltage=v, base=np.zeros_like(t)).force
            out["estimates"][label] = fh
            out["errors"][label] = {
                "mean_error": float(np.mean(fh[window]) / STEP_N - 1),
                "max_error": float(np.max(np.abs(fh[window] - f[window])) / STEP_N)}
    return out


def _heating(sensor, media: dict, biases) -> tuple[dict, dict]:
    cols, summary = {}, {}
    for name, fl in media.items():
        s = sensor.with_fluid(fl)
        summary[name] = {}
        for vb in biases:
            r = self_heating(s.with_bridge(bias=float(vb)), points=81)
            cols.setdefault("x_m", r.x)
            cols[f"rise_{name}_{vb:g}v_k"] = r.rise
            summary[name][f"{vb:g} V"] = {"max_temperature_rise_k": r.max_rise,
                                         "tip_temperature_rise_k": r.tip_rise}
    return cols, summary


def run(out_dir: Path, *, quick: bool, progress) -> dict:
    """Write the figures and tables of docs/theory.md section 16.8; return the numbers."""
    from ..plotting.fluid import plot_fluid_responses, plot_fluid_step, plot_self_heating
    base = presets.prc400()
    media = fluid_media()
    summary: dict = {"temperature_k": TEMPERATURE, "media": {}}
    tables, figures = {}, {}
    for name, fl in media.items():
        modes, band, resp = _modes_and_response(base.with_fluid(fl), 60 if quick else 200)
        modes["piezod"] = piezod_resonance(base, name)
        summary["media"][name] = modes
        cols = tables[f"frf_{name}.csv"] = {"frequency_hz": band}
        for k, g in resp.items():
            tag = k.lower().replace("-", "")
            cols[f"{tag}_real_v_per_n"], cols[f"{tag}_imag_v_per_n"] = g.real, g.imag
        progress(f"[fluid] {name}: f1 = {modes['fluid_frequency_hz'][0] / 1e3:.4g} kHz, "
                 f"Q1 = {modes['quality_factor'][0]:.3g}")
    f = np.geomspace(1e3, 400e3, 300 if quick else 1200)
    figures["frf_media.png"] = plot_fluid_responses(f, {
        name: exact_frequency_response(base.with_fluid(fl), f, loss_factor=1 / 160)
        for name, fl in media.items()})
    step = kalman_step(base, base.with_fluid(media["water"]))
    tables["kalman_step_water.csv"] = {
        "time_s": step["t"], "force_n": step["force"],
        **{f"estimate_{k.split()[-1]}_n": v for k, v in step["estimates"].items()}}
    figures["kalman_step_water.png"] = plot_fluid_step(step["t"], step["force"],
                                                       step["estimates"])
    summary["kalman_step_water"] = step["errors"]
    tables["temperature_profiles.csv"], summary["self_heating"] = _heating(
        base, media, (0.5, 1.0, 2.0, 4.0))
    figures["temperature_profiles.png"] = plot_self_heating(
        {f"{name}, 2 V": self_heating(base.with_fluid(fl)) for name, fl in media.items()})
    write_outputs(out_dir, tables, figures)
    summary["figures"], summary["tables"] = list(figures), list(tables)
    summary["piezod_available"] = summary["media"]["air"]["piezod"] is not None
    return summary
