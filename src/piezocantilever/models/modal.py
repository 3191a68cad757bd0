"""The modal coefficients of DPM-n, computed in one place (docs/theory.md sections 3-4),
and the frequency-domain DPM built on them (receptances, coupled through a fluid with a
tip mass, section 16.4; transfer functions with the static residual of the modes left
out), read by the state-space models, the noise budget, the calibration fits and the
design tools; also the naming of the models' inputs and outputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..beam.modes import ModeSet, check_frequencies, check_positions, mode_set
from ..beam.static import (slope_difference_per_base_acceleration,
                           slope_difference_per_force, tip_deflection_per_base_acceleration,
                           tip_load_shape, uniform_load_deflection)
from ..errors import ParameterError
from ..parameters import Sensor
from ..results import Result
from .fluid_loading import fluid_receptance
from .piezoresistor import voltage_per_slope

__all__ = ["ModalCoefficients", "modal_coefficients", "check_points", "output_labels",
           "input_column", "output_key"]


def check_points(sensor: Sensor, points) -> tuple[float, ...]:
    """The positions x [m] of the extra ``w@x`` outputs, checked to lie on the beam."""
    if points is None or np.size(points) == 0:
        return ()
    x = check_positions(sensor.cantilever.length, points, where="output points")
    return tuple(float(p) for p in x)


def output_labels(points) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The output names ``voltage, tip_deflection, w@x...`` and their units."""
    names = ("voltage", "tip_deflection") + tuple(f"w@{p:.6g}" for p in points)
    units = ("V", "m") + ("m",) * len(points)
    return names, units


def input_column(name: str) -> int:
    """The column of input ``name`` ("force" or "base-acceleration") in [S'', f]."""
    key = name.replace("-", "_")
    if key == "force":
        return 1
    if key == "base_acceleration":
        return 0
    raise ParameterError(f"input = {name!r} must be 'force' or 'base-acceleration'")


def output_key(name: str) -> str:
    """An output's key (``tip-deflection`` -> ``tip_deflection``; ``voltage`` and
    ``w@X`` as they are), the name checked."""
    if name.startswith("w@"):
        return name
    key = name.replace("-", "_")
    if key not in ("voltage", "tip_deflection"):
        raise ParameterError(
            f"output = {name!r} must be 'voltage', 'tip-deflection' or 'w@X'")
    return key


# the per-mode columns of ModalCoefficients: (column, attribute, SI unit)
_COLUMNS = (("omega_rad_per_s", "omega", "rad/s"), ("zeta", "zeta", ""),
            ("tip_shape_per_rtkg", "tip", "1/kg^0.5"),
            ("slope_difference_per_m_rtkg", "slope", "1/(m kg^0.5)"),
            ("participation_rtkg", "participation", "kg^0.5"),
            ("psi_s2_per_rtkg", "psi", "s^2/kg^0.5"))


@dataclass(frozen=True)
class ModalCoefficients(Result):
    """The coefficients of DPM-n (docs/theory.md sections 3-4). Modal arrays
    have shape (n_modes,), output arrays run over the outputs
    ``[voltage, tip_deflection, w@x...]`` (n_outputs = 2 + n_points);
    ``participation`` Gamma_i is the closed form of section 3.1, ``psi`` the
    modal static flexibility phi_i(L) / omega_i^2, ``static_per_base`` the
    output per unit S'' (d'Alembert load -m per length, -m_t at the tip).
    """

    sensor: Sensor
    modes: ModeSet
    omega: np.ndarray  # natural frequencies omega_i [rad/s]
    zeta: np.ndarray  # damping ratios zeta_i [-]
    tip: np.ndarray  # phi_i(L) [1/sqrt(kg)]
    slope: np.ndarray  # a_i = phi_i'(L2) - phi_i'(L1) [1/(sqrt(kg) m)]
    participation: np.ndarray  # Gamma_i [sqrt(kg)]
    psi: np.ndarray  # psi_i [s^2 / sqrt(kg)]
    voltage_per_slope: float  # C_pz, V_o per unit Y = w'(L2) - w'(L1) [V]
    slope_per_force: float  # D2 = g'(L2) - g'(L1), static Y per unit tip force [1/N]
    points: tuple[float, ...]  # positions x of the w@x outputs [m]
    output_coefficients: np.ndarray  # (n_outputs, n_modes): C_pz a_i, phi_i(L), phi_i(x_p)
    static_per_force: np.ndarray  # (n_outputs,) exact: C_pz D2 [V/N], g(L), g(x_p) [m/N]
    static_per_base: np.ndarray  # (n_outputs,) exact, per unit S'' [V s^2/m], [s^2]

    @property
    def n_modes(self) -> int:
        return len(self.omega)

    @property
    def force_residual(self) -> np.ndarray:
        """Static flexibility of the modes left out per unit force, shape
        (n_outputs,): the voltage entry is C_pz D_res (docs/theory.md section 3.4)."""
        return self.static_per_force - self.output_coefficients @ self.psi

    @property
    def base_residual(self) -> np.ndarray:
        """Likewise per unit base acceleration: C_pz D_res,S (section 3.4)."""
        return self.static_per_base + self.output_coefficients @ (
            self.participation / self.omega ** 2)

    def receptance(self, freq_hz) -> np.ndarray:
        """H_i = 1 / (omega_i^2 - omega^2 + 2 j zeta_i omega_i omega), shape
        (n_freq, n_modes), at ``freq_hz`` [Hz] (as
        :func:`~piezocantilever.beam.modes.check_frequencies` takes them); in a
        fluid the diagonal of :meth:`receptance_matrix`."""
        f = check_frequencies(self.sensor, freq_hz)
        if not self.sensor.fluid.is_vacuum:
            return np.diagonal(fluid_receptance(self, f)[0], axis1=1, axis2=2).copy()
        om = 2 * np.pi * f
        w, z = self.omega, self.zeta
        return 1.0 / (w[None, :] ** 2 - om[:, None] ** 2
                      + 2j * (z * w)[None, :] * om[:, None])

    def receptance_matrix(self, freq_hz) -> np.ndarray:
        """The modal receptance matrix H_ij, shape (n_freq, n_modes, n_modes),
        symmetric: diagonal in vacuum, in a fluid that of
        :func:`~piezocantilever.models.fluid_loading.fluid_receptance`."""
        f = check_frequencies(self.sensor, freq_hz)
        if not self.sensor.fluid.is_vacuum:
            return fluid_receptance(self, f)[0]
        H = self.receptance(f)
        return H[:, :, None] * np.eye(self.n_modes)

    def modal_response(self, freq_hz, left, right) -> np.ndarray:
        """sum_ij left_i H_ij(f) right_j, shape (n_freq,), complex.

        The response of the modal output ``left`` (n_modes,) to the modal
        load ``right`` (n_modes,), through the diagonal receptance in vacuum
        and the coupled one in a fluid (:meth:`receptance_matrix`).
        """
        left, right = np.asarray(left, float), np.asarray(right, float)
        if self.sensor.fluid.is_vacuum:
            return self.receptance(freq_hz) @ (left * right)
        return np.einsum("i,fij,j->f", left, self.receptance_matrix(freq_hz), right)

    def transfer(self, freq_hz, *, input: str = "force", output: str = "voltage"
                 ) -> np.ndarray:
        """The DPM-n transfer function with its static residual, shape (n_freq,), complex.

        G = r + sum_ij c_i H_ij b_j with b_j = phi_j(L) for the force [per N]
        and -Gamma_j for the base acceleration [per m/s^2], c_i the output
        coefficient, H the receptance matrix (diagonal in vacuum) and r the
        residual of the modes left out: the static-correction DPM-n with the
        base correction, exact at DC for every n (docs/theory.md section 3).
        In a fluid the base load also carries the fluid's, -d_j G(omega).
        """
        force = input_column(input) == 1
        o = self.output_row(output)
        r = (self.force_residual if force else self.base_residual)[o]
        if not self.sensor.fluid.is_vacuum and not force:  # the fluid loads the base too
            H, base = fluid_receptance(self, check_frequencies(self.sensor, freq_hz))
            return r + np.einsum("i,fij,fj->f", self.output_coefficients[o], H, base)
        b = self.tip if force else -self.participation
        return r + self.modal_response(freq_hz, self.output_coefficients[o], b)

    def columns(self) -> dict:
        """One row per mode: omega_i, zeta_i, phi_i(L), a_i, Gamma_i, psi_i (SI)."""
        return {"mode": np.arange(1, self.n_modes + 1),
                **{name: getattr(self, attr) for name, attr, _ in _COLUMNS}}

    def column_units(self) -> dict:
        return {"mode": "", **{name: unit for name, _, unit in _COLUMNS}}

    def to_dict(self) -> dict:
        """The scalar coefficients and the residuals of the voltage and tip outputs."""
        return {"n_modes": self.n_modes, "voltage_per_slope_v": self.voltage_per_slope,
                "slope_per_force_per_n": self.slope_per_force,
                "static_sensitivity_v_per_n": float(self.static_per_force[0]),
                "force_residual_v_per_n": float(self.force_residual[0]),
                "base_residual_v_s2_per_m": float(self.base_residual[0]),
                "tip_force_residual_m_per_n": float(self.force_residual[1]),
                "tip_base_residual_s2": float(self.base_residual[1])}

    def plot(self):
        """Each mode's share of the static sensitivity
        (:func:`piezocantilever.plotting.modes.plot_modal_contributions`)."""
        from ..plotting.modes import plot_modal_contributions
        share = self.output_coefficients[0] * self.psi / self.static_per_force[0]
        return plot_modal_contributions(share, self.omega / (2 * np.pi))

    def output_row(self, output: str) -> int:
        """The row of :attr:`output_coefficients` of ``output`` ("voltage",
        "tip-deflection" or a field point "w@X")."""
        names = output_labels(self.points)[0]
        key = output_key(output)
        if key not in names:
            raise ParameterError(f"output {output!r} is not one of {list(names)}")
        return names.index(key)


def modal_coefficients(sensor: Sensor, n_modes: int, *, points=()) -> ModalCoefficients:
    """The :class:`ModalCoefficients` of the first ``n_modes`` (1 <= n <=
    :data:`piezocantilever.limits.MAX_MODES`) modes of ``sensor``, with extra
    deflection outputs at ``points`` x [m].

    Examples
    --------
    >>> from piezocantilever import presets
    >>> mc = modal_coefficients(presets.prc400(), 3)
    >>> mc.omega.shape, mc.output_coefficients.shape
    ((3,), (2, 3))
    """
    pts = check_points(sensor, points)
    ms = mode_set(sensor, n_modes)
    pr = sensor.piezoresistor
    omega, phiL = ms.omega, ms.tip()
    a = (ms.shape(np.array([pr.end]), 1) - ms.shape(np.array([pr.start]), 1))[:, 0]
    cpz = float(voltage_per_slope(sensor))
    d2 = float(slope_difference_per_force(sensor))
    x = np.array(pts, dtype=float)
    static_s = -sensor.mass_per_length * uniform_load_deflection(sensor, x) \
        - sensor.cantilever.tip_mass * tip_load_shape(sensor, x)
    return ModalCoefficients(
        sensor=sensor, modes=ms, omega=omega, zeta=np.array(sensor.damping.zeta(ms.n_modes)),
        tip=phiL, slope=a,
        participation=-sensor.bending_stiffness * ms.shape(np.array([0.0]), 3)[:, 0] / omega ** 2,
        psi=phiL / omega ** 2, voltage_per_slope=cpz, slope_per_force=d2, points=pts,
        output_coefficients=np.vstack([cpz * a, phiL, ms.shape(x).T if pts else
                                       np.zeros((0, ms.n_modes))]),
        static_per_force=np.concatenate([[cpz * d2, tip_load_shape(
            sensor, sensor.cantilever.length)], tip_load_shape(sensor, x)]),
        static_per_base=np.concatenate([[
            cpz * slope_difference_per_base_acceleration(sensor),
            tip_deflection_per_base_acceleration(sensor)], static_s]))
