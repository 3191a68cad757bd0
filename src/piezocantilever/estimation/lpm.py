"""The lumped-parameter baseline the paper improves on: the LPM's static
sensitivity and one-mode dynamics inverted, made proper by a second-order
Butterworth low-pass and sampled with a ZOH (docs/theory.md sections 5.3
and 5.4).
"""

from __future__ import annotations

import math

import numpy as np

from ..models import lpm
from ..models.statespace import LinearModel
from ..parameters import Sensor
from ..models.plant import position_input
from .edges import butterworth_delay
from .base import LinearFilterEstimator
from .checks import band_limit, check_design, nyquist_warning

__all__ = ["LPMEstimator"]


class LPMEstimator(LinearFilterEstimator):
    """The lumped-model baseline (docs/theory.md section 5.3).

    Parameters
    ----------
    sensor, dt, n_modes, base_input, warn_nyquist
        The arguments every estimator takes (:func:`~.checks.check_design`); ``n_modes``
        is accepted and not used: the LPM has one mode.
    bandwidth_hz : float, optional
        Cut-off omega_c / 2 pi of the Butterworth band limit [Hz], in (0, fs/2);
        default 20 kHz, at most fs/5 (:func:`~.checks.band_limit`).

    Notes
    -----
    Its static estimate is f (2L - L1 - L2) / (2L): for a resistor on [0, L/3]
    a relative error of exactly 1/1.2 - 1 (docs/theory.md section 5.3).

    Examples
    --------
    >>> from piezocantilever import presets
    >>> est = LPMEstimator(presets.prc400(), dt=1e-6)
    >>> est.filter.Ad.shape
    (3, 3)
    """

    name = "lpm"
    default_bandwidth_hz = 20e3

    def __init__(self, sensor: Sensor, *, dt: float, n_modes: int | None = None,
                 base_input: str = "position", bandwidth_hz: float | None = None,
                 warn_nyquist: bool = True) -> None:
        dt, _, base_input = check_design(sensor, dt, 1 if n_modes is None else n_modes,
                                         base_input)
        bandwidth_hz = band_limit(bandwidth_hz, where="bandwidth_hz", dt=dt,
                                  default_hz=self.default_bandwidth_hz)
        rz = lpm(sensor).realization
        if warn_nyquist:
            nyquist_warning(np.array([math.sqrt(-rz.A[1, 0])]), dt, model="LPM")
        A, B = rz.A, rz.B
        sv = float(rz.C[rz.output_index("voltage"), 0])  # V per m of tip deflection
        meff = 1.0 / B[1, 1]
        mb = -B[1, 0] * meff
        wc = 2 * math.pi * bandwidth_hz
        b0, b1 = wc ** 2, math.sqrt(2) * wc
        dv = meff * wc ** 2 / sv
        # observable canonical form; the base enters as S'' (a position input is turned
        # into it by the centred second difference, models.plant.position_input)
        lm = LinearModel(A=np.array([[0.0, -b0], [1.0, -b1]]),
                         B=np.array([[dv * (-A[1, 0] - b0), mb * wc ** 2],
                                     [dv * (-A[1, 1] - b1), 0.0]]), C=np.array([[0.0, 1.0]]),
                         D=np.array([[dv, 0.0]]), input_names=("voltage", "base"),
                         output_names=("force",), state_names=("l1", "l2"), name="LPM inverse")
        k = sensor.stiffness
        notes = ("LPM baseline: w_L = V_o / S_v with the LPM's uniform-stress sensitivity, "
                 "one-mode dynamics inverted",
                 f"band limit: Butterworth order 2 at {bandwidth_hz:.6g} Hz (makes the two "
                 "derivatives proper)",
                 f"static estimate f = k V_o / S_v with k = {k:.4g} N/m, S_v = {sv:.4g} V/m")
        info = {"model": "LPM", "static_sensitivity": sv / k,
                "bandwidth_hz": float(bandwidth_hz), "m_eff": meff, "m_b": mb,
                "delay_s": butterworth_delay(2, bandwidth_hz)}
        filt = lm.discretize(dt)
        if base_input == "position":
            filt = position_input(filt, base_column=1)
        super().__init__(name=self.name, filt=filt, base_input=base_input, notes=notes,
                         info=info)
        self.n_modes = 1
