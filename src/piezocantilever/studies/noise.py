"""Noise study: the PSD of every noise source of the PRC-400-like sensor, its
minimum detectable force against bandwidth (DPM, static and lumped) and the
bias trade-off. The representative readout values and the three figures:
docs/theory.md section 11.8.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import presets
from ..readout.noise import (SOURCES, Amplifier, NoiseModel, ResistorGeometry, band_grid,
                             bias_tradeoff, hooge_psd, noise_budget, resolution,
                             with_resistor_geometry)
from . import write_outputs

__all__ = ["REPRESENTATIVE_GEOMETRY", "representative_noise", "run"]


REPRESENTATIVE_GEOMETRY = ResistorGeometry(width=10e-6, junction_depth=0.3e-6, legs=2,
                                           sheet_resistance=30.0, carrier_concentration=1e25)


def representative_noise(sensor=None) -> NoiseModel:
    """The representative readout noise of docs/theory.md section 11.8."""
    sensor = sensor or presets.prc400()
    return NoiseModel.from_geometry(
        sensor, REPRESENTATIVE_GEOMETRY, hooge_alpha=1e-5,
        amplifier=Amplifier(voltage_density=4e-9, voltage_corner=10.0,
                            current_density=0.4e-12),
        base_displacement_density=20e-12)


def run(out_dir: Path, *, quick: bool, progress) -> dict:
    """Write noise_psd, mdf_vs_bandwidth and bias_tradeoff (PNG + CSV); return the numbers."""
    sensor = with_resistor_geometry(presets.prc400(), REPRESENTATIVE_GEOMETRY)
    nm = representative_noise(sensor)
    johnson_only = NoiseModel()
    f = np.unique(np.concatenate([np.geomspace(0.1, 300e3, 400 if quick else 1500),
                                  band_grid(sensor, (0.1, 300e3), points=50)]))
    budget = noise_budget(sensor, nm, f)
    highs = np.geomspace(10.0, 100e3, 12 if quick else 40)
    rs = [resolution(sensor, nm, band=(1.0, fh), points=300 if quick else 1500) for fh in highs]
    cols = {"f_hi_hz": highs, **{f"mdf_{k}_n": [getattr(r, f"mdf_{a}") for r in rs] for k, a in
                                 (("dpm", "dynamic"), ("static", "static"), ("lumped", "lumped"))},
            "mdf_johnson_only_n": [resolution(sensor, johnson_only, band=(1.0, fh),
                                              points=200).mdf_static for fh in highs]}
    tr = bias_tradeoff(sensor, nm, band=(1.0, 10e3),
                       biases=np.geomspace(0.25, 10.0, 8 if quick else 25))
    from ..plotting.noise import plot_bias_tradeoff, plot_mdf_bandwidth
    tables = {"noise_psd.csv": budget.columns(), "mdf_vs_bandwidth.csv": cols,
              "bias_tradeoff.csv": tr.columns()}
    figures = {"noise_psd.png": budget.plot(
        title="Noise budget of the PRC-400-like sensor, representative readout noise"),
        "mdf_vs_bandwidth.png": plot_mdf_bandwidth(highs, {
            "DPM, noise referred through $G_f$": cols["mdf_dpm_n"],
            "static gain": cols["mdf_static_n"], "lumped (LPM gain)": cols["mdf_lumped_n"],
            "Johnson noise alone, static gain": cols["mdf_johnson_only_n"]},
            f_lo=1.0, n_modes=nm.n_modes),
        "bias_tradeoff.png": plot_bias_tradeoff(tr)}
    write_outputs(out_dir, tables, figures)

    r10 = resolution(sensor, nm, band=(1.0, 10e3))
    j10 = resolution(sensor, johnson_only, band=(1.0, 10e3))
    # Hooge ~ 1/f crosses the white Johnson floor at H(1 Hz) * 1 Hz / S_J
    knee = float(hooge_psd(sensor, nm, [1.0])[0] / budget.sources["johnson"][0])
    progress(f"[noise] MDF 1 Hz..10 kHz: {r10.mdf_dynamic * 1e9:.3g} nN (DPM), "
             f"Johnson only {j10.mdf_static * 1e9:.3g} nN")
    return {
        "johnson_density_v_per_rthz": float(np.sqrt(budget.sources["johnson"][0])),
        "mdf_johnson_only_1hz_10khz_n": j10.mdf_static,
        "mdf_1hz_10khz_n": {"dpm": r10.mdf_dynamic, "static": r10.mdf_static,
                            "lumped": r10.mdf_lumped},
        "rms_1hz_10khz_v": r10.rms,
        "hooge_johnson_knee_hz": knee,
        "power_per_arm_w": r10.power["per_arm_w"],
        "resistance_ohm": sensor.piezoresistor.resistance,
        "carrier_count": nm.carrier_count,
        "sources": list(SOURCES),
        "bias_for_2_mw_per_arm_v": float(np.sqrt(4 * sensor.piezoresistor.resistance * 2e-3)),
        "figures": list(figures), "tables": list(tables),
    }
