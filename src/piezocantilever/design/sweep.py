"""Vectorised design sweeps: the figures of merit of many cantilever designs
at once (arrays of shape (n_designs,) on a
:class:`~piezocantilever.parameters.SensorArrays`) from the Sensor's closed
forms: stiffness, natural frequencies (:func:`piezocantilever.beam.modes.eigenvalues`),
static sensitivity, the real RHP zero (:mod:`piezocantilever.design.rhp_zero`)
and, in a fluid, Sader's resonances and quality factors; each root-finding
once per distinct group of designs (docs/theory.md section 11.9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Mapping

import numpy as np

from ..beam.fluid import added_mass_coefficient, sader_resonance
from ..beam.modes import beam_mass_fraction, eigenvalues
from ..limits import check_memory
from ..progress import progress
from ..errors import ParameterError
from ..parameters import SWEEP_FIELDS, Sensor, SensorArrays
from ..readout.piezoresistor import static_sensitivity
from ..results import Result
from ..units import parse_quantity
from .rhp_zero import rhp_zero_kappa

__all__ = ["PARAMETERS", "SweepResult", "evaluate", "sweep", "design_arrays", "parse_vary",
           "parse_grid", "vary_count", "QUANTITIES"]

# the parameters a sweep may vary: name -> SI unit
PARAMETERS: dict[str, str] = {name: unit for name, (_, unit) in SWEEP_FIELDS.items()}

# result columns: name -> (unit, description)
QUANTITIES: dict[str, tuple[str, str]] = {
    "stiffness": ("N/m", "static tip stiffness 3 EI / L^3"),
    "sensitivity": ("V/N", "exact static sensitivity"),
    "rhp_zero": ("rad/s", "real right-half-plane zero of force -> voltage (NaN: none)"),
    "rhp_zero_ratio": ("", "that zero over omega_1"),
    "tip_mass_ratio": ("", "m_t / (m L)"),
}

VARY_EXAMPLE = "thickness=2um:5um:100 (START:STOP:COUNT, evenly spaced) or end=50um,80um,120um"
_LOCAL_PIECE = 20_000


@dataclass(frozen=True)
class SweepResult(Result):
    """Figures of merit of ``n_designs`` designs.

    Arrays have shape (n_designs,) except ``frequencies_hz`` and, in a
    fluid, ``fluid_frequencies_hz`` and ``quality_factors``, (n_designs,
    n_modes); in vacuum those two are None. For a grid sweep, design d sits
    at the grid index ``np.unravel_index(d, shape)`` (C order over ``axes``, first name
    slowest); :meth:`grid` reshapes a quantity accordingly.
    """

    parameters: dict  # varied name -> (n_designs,) values [SI]
    stiffness: np.ndarray  # [N/m]
    frequencies_hz: np.ndarray  # (n_designs, n_modes) [Hz]
    sensitivity: np.ndarray  # [V/N]
    rhp_zero: np.ndarray  # [rad/s]; NaN where the map has no real RHP zero
    rhp_zero_ratio: np.ndarray  # rhp_zero / omega_1 [-]
    tip_mass_ratio: np.ndarray  # mu [-]
    fluid_frequencies_hz: np.ndarray | None = None  # Sader's omega_R / 2 pi [Hz]
    quality_factors: np.ndarray | None = None  # Sader's Q with the intrinsic one [-]
    axes: dict = field(default_factory=dict)  # grid axes: name -> (n_k,) values
    shape: tuple[int, ...] = ()  # grid shape, () when not a grid

    @property
    def n_designs(self) -> int:
        return len(self.stiffness)

    @property
    def n_modes(self) -> int:
        return self.frequencies_hz.shape[1]

    def quantity(self, name: str) -> np.ndarray:
        """A column of :meth:`columns` by name, shape (n_designs,)."""
        cols = self.columns()
        if name not in cols:
            raise ParameterError(f"quantity {name!r} is not one of {list(cols)}")
        return cols[name]

    def _modal_units(self) -> dict[str, str]:
        """The per-mode columns and their units: f_i, then in a fluid f_R,i and Q_i."""
        pats = [("f{}_hz", "Hz")] + ([] if self.fluid_frequencies_hz is None else
                                      [("fluid_f{}_hz", "Hz"), ("quality_factor_{}", "")])
        return {p.format(i): u for p, u in pats for i in range(1, self.n_modes + 1)}

    def quantity_names(self) -> list[str]:
        """Names :meth:`quantity` accepts."""
        return list(self.columns())

    def grid(self, name: str) -> np.ndarray:
        """A quantity reshaped to the grid, shape ``self.shape``."""
        if not self.shape:
            raise ParameterError("this sweep is a list of designs, not a grid")
        return self.quantity(name).reshape(self.shape)

    def columns(self) -> dict[str, np.ndarray]:
        """Every column, for CSV: the varied parameters, the stiffness, each
        mode's ``f1_hz`` .. (in a fluid also ``fluid_f1_hz`` .. and
        ``quality_factor_1`` ..), then the other :data:`QUANTITIES`."""
        modal = [v[:, i] for v in (self.frequencies_hz, self.fluid_frequencies_hz,
                                   self.quality_factors) if v is not None
                 for i in range(self.n_modes)]  # views, in the order of _modal_units
        return {**self.parameters, "stiffness": self.stiffness,
                **dict(zip(self._modal_units(), modal)),
                **{k: getattr(self, k) for k in QUANTITIES if k != "stiffness"}}

    def column_units(self) -> dict[str, str]:
        """SI unit of each column of :meth:`columns`."""
        return {**{n: PARAMETERS[n] for n in self.parameters},
                **{n: u for n, (u, _) in QUANTITIES.items()}, **self._modal_units()}

    def to_dict(self) -> dict:
        """Designs, grid axes (first, last, count) and each column's finite range."""
        finite = {name: v[np.isfinite(v)] for name, v in self.columns().items()}
        ranges = {n: [float(f.min()), float(f.max())] if f.size else None
                  for n, f in finite.items()}
        return {"n_designs": self.n_designs, "n_modes": self.n_modes,
                "shape": list(self.shape),
                "axes": {k: [float(v[0]), float(v[-1]), len(v)] for k, v in self.axes.items()},
                "ranges": ranges, "units": self.column_units()}

    def plot(self, quantity: str = "sensitivity"):
        """Heat map or line of one quantity (:func:`piezocantilever.plotting.plot_sweep`)."""
        self.quantity(quantity)  # a bad name fails before drawing
        from ..plotting.sweep import plot_sweep
        return plot_sweep(self, quantity)


def design_arrays(vary: Mapping[str, object], *, grid: bool = True, n_modes: int = 0
                  ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], tuple[int, ...]]:
    """``(flat, axes, shape)``: ``flat[name]`` of shape (n_designs,) from the
    SI values to ``vary`` (names of :data:`PARAMETERS`), their Cartesian
    product (first name slowest) with its axes and shape for ``grid``, else
    the arrays themselves (one common length) with empty axes and shape. The
    memory of the sweep, with ``n_modes`` frequencies per design, is checked
    (:func:`piezocantilever.limits.check_memory`) before the grid is built.
    """
    if not vary:
        raise ParameterError("nothing to vary: give at least one parameter")
    _check_names(vary)
    axes = {}
    for name, values in vary.items():
        a = np.atleast_1d(np.asarray(values, dtype=float))
        if a.ndim != 1 or a.size == 0:
            raise ParameterError(f"values of {name!r} must be a non-empty 1-D array, "
                                 f"got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"values of {name!r} hold a non-finite number")
        axes[name] = a
    if not grid:
        lengths = {n: len(a) for n, a in axes.items()}
        if len(set(lengths.values())) != 1:
            raise ParameterError(f"design arrays must have one common length, got {lengths}")
    n = math.prod(len(a) for a in axes.values()) if grid else len(next(iter(axes.values())))
    _check_sweep_memory(n, len(axes), n_modes)
    if not grid:
        return dict(axes), {}, ()
    mesh = np.meshgrid(*axes.values(), indexing="ij")
    return {n: m.ravel() for n, m in zip(axes, mesh)}, axes, tuple(len(a) for a in axes.values())


def _check_names(names) -> None:
    for name in names:
        if name not in PARAMETERS:
            raise ParameterError(f"cannot vary {name!r}; choose from {sorted(PARAMETERS)}")


def _check_sweep_memory(n: int, n_axes: int, n_modes: int) -> None:
    """Refuse a sweep of ``n`` designs whose columns would not fit in memory."""
    # per design: the varied values (twice: input and result), every parameter
    # while a piece is evaluated, the frequencies and the other quantities
    columns = 2 * n_axes + len(PARAMETERS) + n_modes + len(QUANTITIES)
    check_memory(8.0 * n * columns, what=f"a sweep of {n:.4g} designs", flag="--vary",
                 hint="sweep fewer designs, or split the sweep")


def _split_vary(text: str) -> tuple[str, str, list[str] | None]:
    """(name, spec, [START, STOP, COUNT] or None for a list) of ``NAME=SPEC``,
    the name and the form checked."""
    name, sep, spec = (text or "").partition("=")
    name = name.strip()
    if not sep or not spec.strip():
        raise ParameterError(f"--vary {text!r} must read NAME=SPEC, e.g. {VARY_EXAMPLE}")
    if name not in PARAMETERS:
        raise ParameterError(f"--vary {text!r}: cannot vary {name!r}; choose from "
                             f"{', '.join(sorted(PARAMETERS))}")
    if ":" not in spec:
        return name, spec, None
    parts = spec.split(":")
    if len(parts) != 3:
        raise ParameterError(f"--vary {text!r}: a range reads START:STOP:COUNT")
    count_text = parts[2].strip()
    if not count_text.isascii() or not count_text.isdigit() or len(count_text) > 18:
        raise ParameterError(f"--vary {text!r}: COUNT = {parts[2]!r} is not a whole number")
    if int(count_text) < 1:
        raise ParameterError(f"--vary {text!r}: COUNT = {int(count_text)} must be >= 1")
    return name, spec, parts


def vary_count(text: str) -> int:
    """How many values ``NAME=SPEC`` asks for, read from the text alone: nothing
    is parsed into numbers or built (:func:`parse_vary` for the values).

    Examples
    --------
    >>> vary_count("thickness=2um:4um:1000000"), vary_count("end=50um,80um")
    (1000000, 2)
    """
    _, spec, parts = _split_vary(text)
    return int(parts[2]) if parts is not None else spec.count(",") + 1


def parse_grid(texts, *, n_modes: int = 3) -> dict[str, np.ndarray]:
    """Name -> SI values of several ``--vary`` specs (:func:`parse_vary`), in
    the order given, for a grid of their product. Each name, that none
    repeats, and the memory of the grid's sweep with ``n_modes`` frequencies
    per design are checked from the text before any value is built."""
    counts: dict[str, int] = {}
    for text in texts:
        name = _split_vary(text)[0]
        if name in counts:
            raise ParameterError(f"--vary {name} is given twice")
        counts[name] = vary_count(text)
    if not counts:
        raise ParameterError("nothing to vary: give at least one --vary NAME=SPEC")
    _check_sweep_memory(math.prod(counts.values()), len(counts), n_modes)
    return dict(parse_vary(text) for text in texts)


def parse_vary(text: str) -> tuple[str, np.ndarray]:
    """``NAME=START:STOP:COUNT`` or ``NAME=V1,V2,...`` -> (name, SI values).

    Values are SI numbers or quantities with units (``"2um"``); a range
    gives COUNT evenly spaced values, its memory checked first.

    Examples
    --------
    >>> parse_vary("thickness=2um:4um:3")[1].tolist()
    [2e-06, 3e-06, 4e-06]
    """
    name, spec, parts = _split_vary(text)
    unit = PARAMETERS[name]
    where = f"--vary {name}"
    if parts is not None:
        count = int(parts[2])
        check_memory(8.0 * count, what=f"{count} values of {name}", flag=where)
        start = parse_quantity(parts[0].strip(), unit, where=where, bare="si")
        stop = parse_quantity(parts[1].strip(), unit, where=where, bare="si")
        return name, np.linspace(start, stop, count)
    values = [parse_quantity(v.strip(), unit, where=where, bare="si") for v in spec.split(",")]
    return name, np.array(values)


def _designs(sensor: Sensor, params: Mapping[str, np.ndarray], varied) -> SensorArrays:
    """The designs as :class:`SensorArrays`; an impossible one is refused with
    the Sensor's own message for the first such design."""
    designs = SensorArrays.around(sensor, params)
    bad = designs.invalid()
    if np.any(bad):
        d = int(np.argmax(bad))
        shown = ", ".join(f"{n} = {designs.value(n)[d]:.6g} {PARAMETERS[n]}".rstrip()
                          for n in varied)
        try:
            designs.sensor(d)
        except ParameterError as exc:
            raise ParameterError(f"design {d} ({shown}): {exc}") from None
        raise ParameterError(f"design {d} ({shown}) is not a valid sensor")  # pragma: no cover
    return designs


def _unique_rows(*cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct rows of the stacked columns, shape (n_unique, n_cols), and the
    inverse index (n,), by one lexicographic sort (``np.unique(axis=0)``
    sorts a structured view instead, which costs more)."""
    order = np.lexsort(cols[::-1])
    stacked = np.stack([c[order] for c in cols], axis=1)
    new = np.ones(len(order), dtype=bool)
    new[1:] = np.any(stacked[1:] != stacked[:-1], axis=1)
    ids = np.cumsum(new) - 1
    inv = np.empty(len(order), dtype=np.intp)
    inv[order] = ids
    return stacked[new], inv


def evaluate(sensor: Sensor, parameters: Mapping[str, np.ndarray], *,
             n_modes: int = 3) -> SweepResult:
    """Figures of merit (a :class:`SweepResult`, no grid) of the designs
    ``sensor`` with ``parameters`` (names of :data:`PARAMETERS` -> SI arrays
    of shape (n_designs,)), ``n_modes`` natural frequencies each.

    Examples
    --------
    >>> import numpy as np
    >>> from piezocantilever import presets
    >>> r = evaluate(presets.prc400(), {"thickness": np.array([3.5e-6])})
    >>> round(float(r.stiffness[0]), 3), round(float(r.rhp_zero_ratio[0]), 2)
    (1.415, 6.08)
    """
    if not parameters:
        raise ParameterError("nothing to evaluate: give at least one parameter array")
    _check_names(parameters)
    lengths = {len(np.atleast_1d(v)) for v in parameters.values()}
    if len(lengths) != 1:
        raise ParameterError(f"design arrays must have one common length, got {lengths}")
    s = _designs(sensor, {k: np.atleast_1d(v) for k, v in parameters.items()},
                 list(parameters))
    mu = s.tip_mass_ratio
    scale = s.frequency_scale  # Omega [rad/s]
    umu, inv = _unique_rows(mu)
    lam_u = eigenvalues(n_modes, umu[:, 0])  # (n_unique, n_modes)
    omega = lam_u[inv] ** 2 * scale[:, None]
    fluid_hz = quality = None
    if not sensor.fluid.is_vacuum:
        fluid_hz, quality = _in_fluid(sensor, s, beam_mass_fraction(lam_u, umu[:, 0])[inv],
                                      omega)
    L, pr = s.cantilever.length, s.piezoresistor
    xi, inv = _unique_rows(pr.start / L, np.minimum(pr.end / L, 1.0))
    kappa = rhp_zero_kappa(xi[:, 0], xi[:, 1])[inv]
    zero = 2 * kappa ** 2 * scale
    return SweepResult(parameters={k_: np.array(s.value(k_)) for k_ in parameters},
                       stiffness=s.stiffness, frequencies_hz=omega / (2 * math.pi),
                       sensitivity=static_sensitivity(s), rhp_zero=zero,
                       rhp_zero_ratio=zero / omega[:, 0], tip_mass_ratio=mu,
                       fluid_frequencies_hz=fluid_hz, quality_factors=quality)


def _in_fluid(sensor: Sensor, s: SensorArrays, fraction: np.ndarray, omega: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """Sader's resonances [Hz] and quality factors (with the intrinsic Q of the
    base sensor's damping) of every design and mode, shapes (n_designs, n_modes)."""
    b = np.asarray(s.cantilever.width)[:, None]
    c = added_mass_coefficient(sensor.fluid, b, np.asarray(s.mass_per_length)[:, None],
                               fraction)
    omega_r, _, q_fluid = sader_resonance(sensor.fluid, b, omega, c)
    q_int = 1.0 / (2.0 * np.array(sensor.damping.zeta(omega.shape[1])))
    return omega_r / (2 * math.pi), 1.0 / (1.0 / q_fluid + 1.0 / q_int[None, :])


def _concat(parts: list[SweepResult], names) -> SweepResult:
    def cat(values):
        return None if values[0] is None else np.concatenate(values)
    arrays = [f.name for f in fields(SweepResult) if f.name not in ("parameters", "axes", "shape")]
    return SweepResult(parameters={n: cat([r.parameters[n] for r in parts]) for n in names},
                       **{a: cat([getattr(r, a) for r in parts]) for a in arrays})


def sweep(sensor: Sensor, *, vary: Mapping[str, object], grid: bool = True,
          n_modes: int = 3, chunk_size: int | None = None, scheduler=None) -> SweepResult:
    """The :class:`SweepResult` of the designs around ``sensor`` given by
    ``vary`` (names of :data:`PARAMETERS` -> SI values): their Cartesian
    product (``grid``) or a list, ``n_modes`` frequencies each.

    The sweep runs in pieces of ``chunk_size`` designs (default 20 000 here,
    so that the root finders' work arrays stay in cache; 50 000 on Dask)
    under a progress bar (:func:`piezocantilever.progress.progress`). With
    ``scheduler`` (a Dask address ``tcp://host:8786`` or a client; the
    ``dask`` extra) each piece is a task on that cluster; the numbers agree
    with one process to round-off, each root being found elementwise to 4
    eps relative from brackets that depend on the piece only through the
    tip-mass-ratio table of :func:`~piezocantilever.beam.modes.eigenvalues`.
    """
    eigenvalues(n_modes, 0.0)  # a mode count beyond the cap fails before anything else
    # in a fluid each mode has three columns: f_i, Sader's f_R,i and Q_i
    flat, axes, shape = design_arrays(vary, grid=grid, n_modes=n_modes * (
        1 if sensor.fluid.is_vacuum else 3))
    n = len(next(iter(flat.values())))
    if chunk_size is not None and (isinstance(chunk_size, bool) or chunk_size < 1):
        raise ParameterError(f"chunk_size = {chunk_size!r} must be an integer >= 1")
    size = int(chunk_size or (_LOCAL_PIECE if scheduler is None else 50_000))
    if scheduler is None and size >= n:
        r = evaluate(sensor, flat, n_modes=n_modes)
    else:
        # validate everything up front, so no remote task fails on bad input
        _designs(sensor, flat, list(flat))
        pieces = [{k: v[i:i + size] for k, v in flat.items()} for i in range(0, n, size)]
        with progress(total=n, desc="sweep", unit="design") as bar:
            if scheduler is None:
                parts = []
                for piece in pieces:
                    parts.append(evaluate(sensor, piece, n_modes=n_modes))
                    bar.update(len(parts[-1].stiffness))
            else:
                parts = _run_on_dask(scheduler, sensor, pieces, n_modes, bar)
        r = _concat(parts, list(flat))
    return replace(r, axes=axes, shape=shape)


def _run_on_dask(scheduler, sensor, pieces, n_modes, bar) -> list[SweepResult]:
    from ..cluster import dask_client
    with dask_client(scheduler, what="a sweep") as (distributed, client):
        futures = client.map(evaluate, [sensor] * len(pieces), pieces, n_modes=n_modes,
                             pure=False)
        sizes = {f.key: len(next(iter(p.values()))) for f, p in zip(futures, pieces)}
        for done in distributed.as_completed(futures):
            bar.update(sizes[done.key])
        return client.gather(futures)
