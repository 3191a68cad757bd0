"""The calibration's result records: each fitted parameter and the whole fit
(:func:`piezocantilever.calibration.calibrate`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..errors import CalibrationError
from ..io.naming import key
from ..models.cantilever import modal_coefficients
from ..parameters import Sensor
from ..readout.noise import thermomechanical_psd
from ..readout.piezoresistor import static_sensitivity
from ..results import Result
from .data import FRFData, ThermalData
from .parameters import NUISANCE

__all__ = ["FittedParameter", "CalibrationResult", "RESIDUAL_UNITS", "frf_model",
           "thermal_model"]

# data set -> unit of its residuals: volts for static data, a log ratio otherwise
RESIDUAL_UNITS = {"static": "V", "frf": "-", "thermal": "-"}


@dataclass(frozen=True)
class FittedParameter:
    """One fitted parameter, in SI units.

    ``value`` and ``std`` are None when the data cannot determine the
    parameter (``identifiable`` False); ``note`` says why, or what the value
    is conditional on.
    """

    name: str
    unit: str
    nominal: float
    value: float | None
    std: float | None
    identifiable: bool
    note: str = ""

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class CalibrationResult(Result):
    """Outcome of :func:`calibrate`."""

    parameters: tuple  # FittedParameter, in the order asked for
    correlation: np.ndarray  # (n_fitted, n_fitted) of the determined parameters
    correlation_names: tuple  # ... named here
    # nuisance parameters (voltage_offset [V], noise_floor [V^2/Hz]): name -> (value, std)
    nuisance: dict
    # unweighted residuals of each data set: [V] for static, [-] (log ratio; real part
    # then phase) for frf and thermal
    residuals: dict
    sigma: dict  # the noise level of each data set, its weight
    sensor: Sensor  # the nominal sensor with the determined parameters replaced
    nominal_sensor: Sensor
    n_modes: int
    temperature: float
    success: bool
    message: str
    data: dict = field(default_factory=dict, repr=False)
    notes: tuple = ()

    def parameter(self, name: str) -> FittedParameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise CalibrationError(f"no fitted parameter {name!r}; fitted: "
                               f"{[p.name for p in self.parameters]}")

    def to_dict(self) -> dict:
        return {
            "parameters": [p.to_dict() for p in self.parameters],
            "correlation": {"names": list(self.correlation_names),
                            "matrix": self.correlation.tolist()},
            "nuisance": {k: {"value": v, "std": s, "unit": NUISANCE[k].unit}
                         for k, (v, s) in self.nuisance.items()},
            "rms_residual": {k: float(np.sqrt(np.mean(np.abs(r) ** 2)))
                             for k, r in self.residuals.items()},
            "sigma": dict(self.sigma),
            # the unit of each data set's residuals, rms_residual and sigma
            "residual_units": {k: RESIDUAL_UNITS[k] for k in self.residuals},
            "n_modes": self.n_modes, key("temperature", "K"): self.temperature,
            "success": self.success, "message": self.message, "notes": list(self.notes),
        }

    def columns(self) -> dict:
        """One row per fitted parameter: name, unit, nominal, value, std
        (NaN where not identifiable), identifiable; the units differ by row, so
        :meth:`column_units` is empty and the ``unit`` column gives them."""
        ps = self.parameters
        out = {n: np.array([getattr(p, n) for p in ps]) for n in ("name", "unit")}
        out.update({n: np.array([np.nan if getattr(p, n) is None else getattr(p, n)
                                 for p in ps], float) for n in ("nominal", "value", "std")})
        out["identifiable"] = np.array([p.identifiable for p in ps])
        return out

    def model_curves(self) -> dict:
        """Each data set with the fitted model over it (what :meth:`plot` draws).

        Data set name -> ``x`` and ``data`` (the measurement), ``model_x``
        and ``model`` (the fitted model), ``kind``; SI units.
        """
        v0 = self.nuisance.get("voltage_offset", (0.0, None))[0]
        floor = self.nuisance.get("noise_floor", (0.0, None))[0]
        out = {}
        for k, d in self.data.items():
            if k == "static":
                ff = np.linspace(d.force.min(), d.force.max(), 50)
                out[k] = {"x": d.force, "data": d.voltage, "model_x": ff,
                          "model": static_sensitivity(self.sensor) * ff + v0, "kind": k}
            elif k == "frf":
                out[k] = {"x": d.freq, "data": d.response, "model_x": d.freq,
                          "model": frf_model(self.sensor, d, self.n_modes), "kind": d.kind}
            else:
                out[k] = {"x": d.freq, "data": d.psd, "model_x": d.freq, "kind": k,
                          "model": thermal_model(self.sensor, d, self.n_modes,
                                                  self.temperature, floor)}
        return out

    def plot(self, **options):
        """Data against the fitted model, one panel per data set
        (:func:`piezocantilever.plotting.calibration.plot_calibration`)."""
        from ..plotting.calibration import plot_calibration
        return plot_calibration(self, **options)


# -- the forward models (module docstring of piezocantilever.calibration.fit) -----------
def frf_model(sensor: Sensor, d: FRFData, n_modes: int) -> np.ndarray:
    """The response of ``d``'s kind (V_o, or the relative tip deflection, per S'';
    or V_o per tip force), shape (n_freq,), from the DPM-n with its static residual."""
    mc = modal_coefficients(sensor, n_modes)
    source = "force" if d.kind.startswith("force") else "base-acceleration"
    output = "voltage" if d.kind.endswith("voltage") else "tip-deflection"
    return mc.transfer(d.freq, input=source, output=output)


def thermal_model(sensor: Sensor, d: ThermalData, n_modes: int, temperature: float,
                  floor: float) -> np.ndarray:
    """The thermomechanical PSD at ``d``'s frequencies plus a white ``floor`` [V^2/Hz]."""
    return thermomechanical_psd(sensor, d.freq, temperature=temperature,
                                n_modes=n_modes) + floor
