"""Software in the loop: the exported C controller step inside the Python
closed-loop simulation (docs/theory.md sections 8 and 14).

:class:`ExportedController` is the ``controller_step`` hook of
:func:`~piezocantilever.control.simulate_loop`; :func:`run_sil` runs the same
loop with the Python controller and with the exported one and reports both
loops' metrics. Unlike :func:`~piezocantilever.export.verify.verify`, which
replays in a child process, software in the loop loads the folder's compiled
C into this process: run it only on folders whose code you would run.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import tempfile
import warnings
from pathlib import Path

from ..control import simulate_loop
from .c_host import compile_library, state_structure
from .manifest import load_manifest
from .realization import ExportError

__all__ = ["ExportedController", "run_sil"]


class ExportedController:
    """The exported controller step of ``directory`` as a Python callable.

    ``controller(voltage_v, stage_position_m, fd, fd1, fd2) -> (u, f_hat)``
    calls ``NAME_step`` of the folder's ``NAME.c``, compiled into a shared
    library, once through ctypes (NaN marks a missing sample, as in C); the
    loop applies its command in place of its own estimator and control law.
    The state starts at ``NAME_init``. :attr:`state` reads the C state struct
    (a ctypes mirror, its size checked against the compiled one).

    Parameters
    ----------
    directory : path-like
        An export folder of a controller with the ``c`` target.
    compiler : str, optional
        C compiler (default ``$CC`` or ``cc``).
    """

    def __init__(self, directory, *, compiler: str | None = None) -> None:
        self.directory = Path(directory)
        self.manifest = load_manifest(self.directory)
        if self.manifest["kind"] != "controller":
            raise ExportError(f"{str(self.directory)!r} holds an estimator export; the loop "
                              "needs a controller (export with --controller)")
        self._tmp = tempfile.TemporaryDirectory(prefix="pc-sil-")
        lib_path = compile_library(self.directory, self._tmp.name, manifest=self.manifest,
                                   compiler=compiler)
        self._lib = ctypes.CDLL(str(lib_path))
        self._State = state_structure(self.manifest, self._lib)
        self._s, name = self._State(), self.manifest["name"]
        real = ctypes.c_float if self.manifest["precision"] == "single" else ctypes.c_double
        ps = ctypes.POINTER(self._State)
        for what, argtypes, restype in (
                ("init", [ps], None), ("reset", [ps, real], None),
                ("step", [ps, real, real, real, real, real, ctypes.POINTER(real)], real)):
            f = getattr(self._lib, f"{name}_{what}")
            f.argtypes, f.restype = argtypes, restype
            setattr(self, f"_{what}", f)
        self._u = real(0.0)
        self._ps, self._pu = ctypes.byref(self._s), ctypes.byref(self._u)
        self.init()

    def init(self) -> None:
        """``NAME_init``: rest at the design's surface position."""
        self._init(self._ps)

    def reset(self, stage_position_m: float) -> None:
        """``NAME_reset``: rest at ``stage_position_m`` [m]."""
        self._reset(self._ps, float(stage_position_m))

    def __call__(self, voltage_v, stage_position_m, fd, fd1, fd2) -> tuple[float, float]:
        fh = self._step(self._ps, voltage_v, stage_position_m, fd, fd1, fd2, self._pu)
        return float(self._u.value), float(fh)

    @property
    def state(self) -> dict:
        """The C state struct as a dict (arrays as lists)."""
        values = {name: getattr(self._s, name) for name, _ in self._State._fields_}
        return {k: list(v) if isinstance(v, ctypes.Array) else v for k, v in values.items()}

    def close(self) -> None:
        """Remove the compiled library's temporary folder."""
        self._tmp.cleanup()


def run_sil(design, directory, *, trajectory, duration: float, seed: int = 0,
            faults=None, metrics_start: float = 0.0, compiler: str | None = None) -> dict:
    """The loop of ``design`` run with its Python controller and with the
    exported C step of ``directory`` (python engine both), on the same
    plant, noise and trajectory.

    Returns
    -------
    dict
        ``python`` and ``exported``: the :meth:`LoopResult.metrics` of each
        run; ``rms_error_ratio`` exported / python RMS tracking error;
        ``results``: the two LoopResults.
    """
    ctrl = ExportedController(directory, compiler=compiler)
    try:
        kw = dict(design.loop, trajectory=trajectory, duration=duration, seed=seed,
                  numerics=dataclasses.replace(design.loop["numerics"], engine="python"))
        if faults is not None:
            kw["faults"] = faults
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ctrl.reset(kw["surface"].position)
            a = simulate_loop(design.sensor, **kw)
            b = simulate_loop(design.sensor, controller_step=ctrl, **kw)
    finally:
        ctrl.close()
    ma, mb = a.metrics(start=metrics_start), b.metrics(start=metrics_start)
    ratio = mb["rms_error_n"] / ma["rms_error_n"] if ma["rms_error_n"] > 0 else math.nan
    return {"python": ma, "exported": mb, "rms_error_ratio": ratio, "results": (a, b)}
