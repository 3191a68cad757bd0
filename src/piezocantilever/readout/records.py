"""Readout noise in time, and the per-sample noise an estimator assumes: what the
noise model of :mod:`piezocantilever.readout.noise` (docs/theory.md sections 11
and 20.4) gives a simulated record and a Kalman filter."""

from __future__ import annotations

import math

import numpy as np

from ..beam.modes import max_frequency_hz
from ..parameters import ParameterError, Sensor
from ..validation import integer, positive
from .noise_model import NoiseModel, completion_resistance
from .noise import johnson_arm_psd, noise_budget

__all__ = ["white_voltage_density", "base_noise_std", "noise_record"]


def white_voltage_density(sensor: Sensor, noise: NoiseModel) -> float:
    """The white floor of the output voltage noise [V/sqrt(Hz)]: the Johnson noise
    of the four arms and the amplifier's white voltage and current noise,
    sqrt(S_J + G_a^2 (e_n^2 + i_n^2 (R^2 + R_c^2) / 4)) (module docstring),
    what a Kalman filter takes as its measurement noise."""
    a = noise.amplifier
    R, Rc = sensor.piezoresistor.resistance, completion_resistance(sensor, noise)
    white_amp = sensor.bridge.gain ** 2 * (
        a.voltage_density ** 2 + a.current_density ** 2 * (R ** 2 + Rc ** 2) / 4)
    return math.sqrt(sum(johnson_arm_psd(sensor, noise).values()) + white_amp)


def base_noise_std(noise: NoiseModel, *, base_input: str, dt: float) -> float | None:
    """RMS per sample of the base sensor's white noise [m or m/s^2], sampled at
    ``dt`` [s]: density x sqrt(1 / (2 dt)) (one-sided density over the Nyquist
    band); None when the noise model gives the base sensor no noise."""
    if base_input not in ("position", "acceleration"):
        raise ParameterError(f"base_input = {base_input!r} must be 'position' or "
                             "'acceleration'")
    d = noise.base_displacement_density if base_input == "position" \
        else noise.base_acceleration_density
    return None if d == 0 else d * math.sqrt(0.5 / dt)


def noise_record(sensor: Sensor, noise: NoiseModel, *, n: int, dt: float,
                 rng: np.random.Generator) -> np.ndarray:
    """A record of the output voltage noise [V], shape (n,), whose one-sided PSD
    is the budget's total (:func:`noise_budget`) at the record's frequencies.

    Spectral synthesis: bin k of the real FFT is a complex Gaussian of variance
    S(f_k) n / (2 dt), so that the periodogram 2 dt |X_k|^2 / n has mean S(f_k)
    and the variance of the record is the integral of S up to the Nyquist
    frequency. The DC bin is zero (the 1/f terms have no finite value there);
    frequencies above :func:`~piezocantilever.beam.modes.max_frequency_hz` take
    the PSD at that limit, where no beam model holds.
    """
    n, dt = integer(n, where="n", lo=2), positive(dt, where="dt", unit="s")
    f = np.fft.rfftfreq(n, dt)[1:]
    top = max_frequency_hz(sensor) * (1 - 1e-9)
    S = noise_budget(sensor, noise, np.minimum(f, top)).total
    scale = np.sqrt(S * n / (2 * dt))
    X = np.zeros(f.size + 1, dtype=complex)
    X[1:] = scale * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)) / math.sqrt(2)
    if n % 2 == 0:  # the Nyquist bin is real, with twice the variance of its real part
        X[-1] = scale[-1] * rng.standard_normal()
    return np.fft.irfft(X, n)
