"""The distributed-parameter (DPM-n) and lumped-parameter (LPM) cantilever
models in state-space form, the piezoresistor's voltage an output (their
coefficients: :mod:`piezocantilever.models.modal`), each in two realisations
with the outputs ``[voltage, tip_deflection, w@x...]``: ``derivative_inputs``
with the paper's inputs U = [S'', f, f', f''] and state [q; q']
(docs/theory.md sections 3.2-3.3), and ``realization`` with inputs [S'', f],
exact under ZOH for a piecewise-constant force, which time simulation runs
(section 3.4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..beam.exact import exact_response
from ..beam.fluid import fluid_modes
from ..beam.modes import ModeSet, check_frequencies, max_frequency_hz, mode_set
from ..beam.static import tip_load_shape
from ..errors import ParameterError
from ..parameters import Sensor
from .fluid_loading import fluid_loading, fluid_modal_matrices
from .modal import (ModalCoefficients, check_points, input_column, modal_coefficients,
                    output_key, output_labels)
from .piezoresistor import voltage_per_slope
from .statespace import LinearModel

__all__ = ["CantileverModel", "ModalCoefficients", "modal_coefficients", "dpm", "lpm",
           "lumped_sensitivity", "FORMS", "INPUTS", "MODELS", "build_model",
           "exact_frequency_response", "check_frequencies", "max_frequency_hz"]

FORMS = ("classical", "static-correction")
MODELS = ("dpm", "lpm")
INPUTS = ("base_acceleration", "force", "force_rate", "force_acceleration")
_INPUT_UNITS = ("m/s^2", "N", "N/s", "N/s^2")


def _lumped_shape(sensor: Sensor, x) -> np.ndarray:
    """w(x) / w_L of the LPM: the static tip-load shape g(x) / g(L) (docs/theory.md section 5)."""
    return tip_load_shape(sensor, np.asarray(x, dtype=float)) / tip_load_shape(
        sensor, sensor.cantilever.length)


@dataclass(frozen=True)
class CantileverModel:
    """A cantilever sensor model: DPM-n (either form) or the LPM."""

    sensor: Sensor
    kind: str  # "dpm" or "lpm"
    form: str  # "classical", "static-correction" or "lumped"
    n_modes: int
    points: tuple[float, ...]  # positions x of the extra w@x outputs [m]
    # inputs [S'', f, f', f''] (the paper's U), states [q; q']
    derivative_inputs: LinearModel
    realization: LinearModel  # inputs [S'', f], same outputs: the form simulated
    modes: ModeSet | None  # the beam modes (DPM only)
    coefficients: ModalCoefficients | None = None  # the modal coefficients (DPM only)

    def __repr__(self) -> str:
        """One line: the model, its states and signals (``realization`` holds the matrices)."""
        rz = self.realization
        return (f"CantileverModel({self.name}, form={self.form!r}, {rz.n_states} states, "
                f"inputs {list(rz.input_names)}, outputs {list(rz.output_names)})")

    @property
    def name(self) -> str:
        if self.kind == "lpm":
            return "LPM"
        return f"DPM-{self.n_modes}" + ("" if self.form == "classical" else " (static corr.)")

    def frequency_response(self, freq_hz, *, input: str = "force",
                           output: str = "voltage") -> np.ndarray:
        """Transfer function at ``freq_hz``, shape (n_freq,), complex.

        ``input`` is ``"force"`` [per N] or ``"base-acceleration"``
        [per m/s^2]; ``output`` is ``"voltage"`` [V], ``"tip-deflection"`` [m]
        or ``"w@x"``.
        """
        o, i = self._channel(input, output)
        return self.realization.frequency_response(check_frequencies(self.sensor, freq_hz))[o, i]

    def _channel(self, input: str, output: str) -> tuple[int, int]:
        """(output row, input column) of a channel in :attr:`realization`."""
        return self.realization.output_index(output_key(output)), input_column(input)

    def sensitivity(self, *, input: str = "force", output: str = "voltage") -> float:
        """The model's static output per unit constant input (channels as in
        :meth:`frequency_response`; by default V_o per newton [V/N]). For the
        classical DPM-n and the LPM it differs from the exact C_pz D2
        (:func:`piezocantilever.readout.static_sensitivity`) that the
        static-correction form reproduces."""
        return float(self.realization.dc_gain()[self._channel(input, output)])

    def zeros(self, *, input: str = "force", output: str = "voltage") -> np.ndarray:
        """Transmission zeros [rad/s] of one input-output channel, sorted by |z|:
        the finite generalised eigenvalues of the Rosenbrock pencil,
        balanced first (docs/theory.md section 3.6)."""
        rz = self.realization
        o, i = self._channel(input, output)
        return _siso_zeros(rz.A, rz.B[:, [i]], rz.C[[o]], rz.D[[o]][:, [i]])

    def is_minimum_phase(self, **channel) -> bool:
        """True when no zero of the channel lies in the right half plane."""
        return bool(np.all(self.zeros(**channel).real <= 0))

    def deflection_field(self, x, states: np.ndarray, force: np.ndarray) -> np.ndarray:
        """w(x, t) [m], shape (n_x, n_time), at positions ``x`` (n_x,) [m] from
        the :attr:`realization`'s ``states`` (n_states, n_time) and the tip
        ``force`` (n_time,) [N] at the same instants (its feedthrough part)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        pts = check_points(self.sensor, x)
        if self.kind == "lpm":
            return _lumped_shape(self.sensor, pts)[:, None] * states[0][None, :]
        mc = modal_coefficients(self.sensor, self.n_modes, points=pts)
        w = mc.output_coefficients[2:] @ states[: self.n_modes]
        if self.form == "static-correction":
            w = w + mc.force_residual[2:, None] * np.asarray(force)[None, :]
        return w

    def simulate(self, t, *, force=None, base_acceleration=None, **options):
        """Time response by exact ZOH discretisation; see
        :func:`piezocantilever.models.simulate.simulate`."""
        from .simulate import simulate
        return simulate(self, t, force=force, base_acceleration=base_acceleration, **options)


def _siso_zeros(A, B, C, D) -> np.ndarray:
    """Finite zeros of a SISO state-space model, sorted by magnitude [rad/s]:
    the Rosenbrock pencil balanced (``scipy.linalg.matrix_balance``), rescaled
    in time by the largest pole and in B, C to unit norm (docs/theory.md
    section 3.6)."""
    n = A.shape[0]
    Ab, T = scipy.linalg.matrix_balance(A, permute=False, separate=False)
    t = np.diag(T)
    Bb, Cb = B / t[:, None], C * t[None, :]
    c = float(np.max(np.abs(np.linalg.eigvals(Ab)))) or 1.0
    Ab, Bb = Ab / c, Bb / c
    nb = np.linalg.norm(Bb) or 1.0
    nc = np.linalg.norm(Cb) or 1.0
    pencil = np.block([[Ab, Bb / nb], [Cb / nc, D / (nb * nc)]])
    E = np.zeros_like(pencil)
    E[:n, :n] = np.eye(n)
    z = scipy.linalg.eigvals(pencil, E)
    z = z[np.isfinite(z)] * c
    return z[np.argsort(np.abs(z))]


def dpm(sensor: Sensor, n_modes: int, *, form: str = "static-correction",
        points=(), base_correction: bool = False, fluid_method: str = "auto") -> CantileverModel:
    """The assumed-modes model DPM-n (paper eqs. 1-12), in the classical
    (docs/theory.md section 3.2) or the static-correction form (section 3.3),
    with the two-input realisation of section 3.4; coefficients from
    :func:`modal_coefficients`, V_o = C_pz Y (section 4).

    Parameters
    ----------
    sensor : Sensor
    n_modes : int
        Number of modes, 1 <= n <= :data:`piezocantilever.limits.MAX_MODES`.
    form : {"static-correction", "classical"}
        Default static-correction, as on the command line (``--form``).
    points : sequence of float
        Extra positions x [m] at which w(x) is an output.
    base_correction : bool
        Also add the static residual of the base-acceleration input
        D_res,S (section 3.4), and likewise for w_L and w(x): a feedthrough
        of S'' in both realisations that makes the S'' channels exact
        statically for every n too. Off by default, so that the forms are
        exactly those of section 3.
    fluid_method : {"auto", "rational", "frozen"}
        How the sensor's fluid loads the modes (docs/theory.md section 16.4,
        :mod:`piezocantilever.models.fluid_loading`); unused in vacuum. In a
        fluid both realisations have the states [q; q'; fluid states], and
        ``derivative_inputs`` is the realisation with zero columns for f'
        and f'' (the same input-output map).

    Examples
    --------
    >>> from piezocantilever import presets
    >>> m = dpm(presets.prc400(), 2)
    >>> m.derivative_inputs.input_names
    ('base_acceleration', 'force', 'force_rate', 'force_acceleration')
    """
    if form not in FORMS:
        raise ParameterError(f"form = {form!r} must be one of {list(FORMS)}")
    if not isinstance(base_correction, bool):
        raise ParameterError(f"base_correction = {base_correction!r} must be True or False")
    mc = modal_coefficients(sensor, n_modes, points=points)
    n = mc.n_modes
    states = tuple(f"q{i + 1}" for i in range(n)) + tuple(f"q{i + 1}_dot" for i in range(n))
    # D of the two-input realisation: the static residuals of the modes left out
    D2 = np.zeros((len(mc.static_per_force), 2))
    if base_correction:
        D2[:, 0] = mc.base_residual
    if form == "static-correction":
        D2[:, 1] = mc.force_residual
    if sensor.fluid.is_vacuum:
        A = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-np.diag(mc.omega ** 2), -np.diag(2 * mc.zeta * mc.omega)]])
        B2 = np.zeros((2 * n, 2))
        B2[n:] = np.column_stack([-mc.participation, mc.tip])
        B4, D4 = np.zeros((2 * n, 4)), np.zeros((len(D2), 4))
        B4[n:, 0], D4[:, 0] = -mc.participation, D2[:, 0]
        if form == "classical":
            B4[n:, 1] = mc.tip
        else:
            B4[n:, 2] = -2 * mc.zeta * mc.omega * mc.psi
            B4[n:, 3] = -mc.psi
            D4[:, 1] = mc.static_per_force
    else:  # the fluid-loaded plant, the vacuum outputs and static residuals
        loading = fluid_loading(mc, method=fluid_method)
        A, B2 = fluid_modal_matrices(mc, loading)
        B4, D4 = np.hstack([B2, np.zeros_like(B2)]), np.hstack([D2, np.zeros_like(D2)])
        states += tuple(f"q{i + 1}_fluid{k + 1}" for i, fit in enumerate(loading.fits)
                        for k in range(len(fit.poles)))
    Cq = mc.output_coefficients
    C = np.hstack([Cq, np.zeros((Cq.shape[0], A.shape[0] - n))])
    label = f"DPM-{n}" + ("" if form == "classical" else "-sc")
    return _model(sensor, "dpm", form, n, mc.points, A, C, (B2, D2), (B4, D4), states, label,
                  mc)


def _model(sensor, kind, form, n, pts, A, C, two, four, states, label, mc=None):
    """The CantileverModel of system matrix A and outputs C, with its
    two-input ``two`` = (B, D) and four-input ``four`` realisations."""
    names, units = output_labels(pts)

    def lm(B, D, k):
        return LinearModel(A=A, B=B, C=C, D=D, input_names=INPUTS[:k], output_names=names,
                           state_names=states, input_units=_INPUT_UNITS[:k],
                           output_units=units, name=label)
    return CantileverModel(sensor=sensor, kind=kind, form=form, n_modes=n, points=pts,
                           derivative_inputs=lm(*four, 4), realization=lm(*two, 2),
                           modes=None if mc is None else mc.modes, coefficients=mc)


def lumped_sensitivity(sensor: Sensor) -> float:
    """The LPM's static sensitivity C_pz L (L2 - L1) / EI [V/N], too high
    against the exact C_pz D2 by 2L / (2L - L1 - L2) (docs/theory.md section 5.2)."""
    pr = sensor.piezoresistor
    return float(voltage_per_slope(sensor) * sensor.cantilever.length * pr.length
                 / sensor.bending_stiffness)


def lpm(sensor: Sensor, *, points=()) -> CantileverModel:
    """The lumped-parameter model the paper compares against (docs/theory.md
    section 5.1): ``m_eff w_L'' + c w_L' + k w_L = f - m_b S''``, its readout
    :func:`lumped_sensitivity` (section 5.2), w(x) = w_L g(x) / g(L). In a
    fluid (section 16.4) omega_1 and Q_1 are Sader's omega_R and combined Q
    of mode 1, and the base load carries the added mass per length
    (pi/4) rho_f b^2 Re Gamma(omega_R) with the beam's.
    """
    pts = check_points(sensor, points)
    k = sensor.stiffness
    if sensor.fluid.is_vacuum:
        w1 = float(mode_set(sensor, 1).omega[0])
        zeta = sensor.damping.zeta(1)[0]
        mb = 3 * sensor.beam_mass / 8 + sensor.cantilever.tip_mass
    else:
        w1, zeta, mb = _fluid_lumped(sensor)
    meff = k / w1 ** 2
    shape = _lumped_shape(sensor, pts) if pts else []
    A = np.array([[0.0, 1.0], [-w1 ** 2, -2 * zeta * w1]])
    B2 = np.array([[0.0, 0.0], [-mb / meff, 1.0 / meff]])
    # V_o per unit w_L: the force k w_L times the sensitivity per newton
    C = np.vstack([[lumped_sensitivity(sensor) * k, 0.0], [1.0, 0.0]]
                  + [[s, 0.0] for s in shape])
    p = C.shape[0]
    return _model(sensor, "lpm", "lumped", 1, pts, A, C, (B2, np.zeros((p, 2))),
                  (np.hstack([B2, np.zeros((2, 2))]), np.zeros((p, 4))), ("w_L", "w_L_dot"),
                  "LPM")


def _fluid_lumped(sensor: Sensor) -> tuple[float, float, float]:
    """omega_R, zeta = 1 / (2 Q) and m_b of the LPM in the sensor's fluid (frozen at omega_R)."""
    fm = fluid_modes(sensor, 1)
    added = 0.25 * np.pi * sensor.fluid.density * sensor.cantilever.width ** 2 * float(
        fm.gamma[0].real)
    mb = 3 * (sensor.mass_per_length + added) * sensor.cantilever.length / 8 \
        + sensor.cantilever.tip_mass
    return (float(2 * np.pi * fm.fluid_frequency_hz[0]), float(0.5 / fm.quality_factor[0]),
            float(mb))


def build_model(sensor: Sensor, *, model: str, n_modes: int = 4,
                form: str = "static-correction",
                points=()) -> CantileverModel:
    """:func:`dpm` or :func:`lpm` by name, one of :data:`MODELS`.

    The exact (infinite-mode) response is no state-space model; it is
    :func:`exact_frequency_response` and, statically,
    :func:`piezocantilever.readout.static_sensitivity`.
    """
    if model == "dpm":
        return dpm(sensor, n_modes, form=form, points=points)
    if model == "lpm":
        return lpm(sensor, points=points)
    raise ParameterError(f"model = {model!r} must be one of {list(MODELS)} (the exact "
                         "response is exact_frequency_response)")


def exact_frequency_response(sensor: Sensor, freq_hz, *, input: str = "force",
                             output: str = "voltage", loss_factor: float = 0.0) -> np.ndarray:
    """The exact PDE transfer function (docs/theory.md section 9), shape (n_freq,).

    Same channels and units as :meth:`CantileverModel.frequency_response`.
    """
    force = input_column(input) == 1
    out = output_key(output)
    pts = [float(out[2:])] if out.startswith("w@") else None
    r = exact_response(sensor, freq_hz, loss_factor=loss_factor, points=pts)
    if out == "voltage":
        return voltage_per_slope(sensor) * (r.slope_f if force else r.slope_s)
    if out == "tip_deflection":
        return r.tip_f if force else r.tip_s
    return (r.w_f if force else r.w_s)[0]
