"""Checking an export folder on this machine (docs/theory.md section 14).

:func:`verify` compiles the port with the system C compiler (``$CC`` or
``cc``) and the strict flags ``-std=c99 -O2 -Wall -Wextra -Werror
-pedantic``, as a shared library together with a host shim (replay and
timing entry points, :func:`~piezocantilever.export.c_code.shim_source`),
and as the ``check.c`` program. It then

* replays ``test_vectors.csv`` through the library (ctypes) and compares
  every output with the Python reference stored there: the largest absolute
  error and the largest error relative to the output's full scale (its
  largest magnitude over the record). A double-precision port passes within
  1e-12; a single-precision one reports its error against double, in the
  output's unit and as a fraction of full scale, beside the expected error
  of the criterion of :func:`~piezocantilever.export.realization.single_precision_criterion`,
  and passes within 1e-4;
* runs ``check.c`` on the same vectors (the tool a user runs on a target);
* times the step: batches of many calls timed inside C with a monotonic
  clock, the median over the batches, in ns per step.

The folder is only read; everything is built in a temporary folder.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..results import Result
from .c_code import shim_source
from .realization import ExportError

__all__ = ["verify", "VerifyReport", "CFLAGS", "find_compiler", "compile_library",
           "load_manifest"]

CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")


@dataclass(frozen=True)
class VerifyReport(Result):
    """The outcome of :func:`verify`.

    ``max_abs_error`` is that of the force estimate [N]; ``max_rel_error``
    the largest error relative to full scale over all outputs;
    ``outputs`` per output: ``max_abs_error`` (in its unit), ``full_scale``,
    ``max_rel_error``. ``ns_per_step`` the median time of one step [ns];
    ``passed`` max_rel_error <= ``tolerance``.
    """

    directory: str
    name: str
    kind: str
    estimator: str
    controller: str | None
    precision: str
    samples: int
    max_abs_error: float
    max_rel_error: float
    outputs: dict
    tolerance: float
    passed: bool
    ns_per_step: float
    ns_per_step_batches: list
    check_c: dict
    single_precision: dict
    compiler: str
    cflags: list
    version: str
    warnings: list = field(default_factory=list)
    replay: dict = field(default_factory=dict, repr=False)  # column -> array, see columns()

    def to_dict(self) -> dict:
        out = asdict(self)
        del out["replay"]
        # the package version goes in as the JSON documents carry it
        # (io.jsonio.document), with the source commit
        del out["version"]
        return out

    def columns(self) -> dict:
        """The replayed record: ``time_s``, and per output ``<name>_python``
        (the test vector), ``<name>_c`` (the compiled step) and
        ``<name>_error`` (C minus Python)."""
        return dict(self.replay)

    def column_units(self) -> dict:
        from .writer import _unit_of
        return {c: _unit_of(c.rsplit("_", 1)[0]) if c != "time_s" else "s"
                for c in self.replay}

    def plot(self, **options):
        from ..plotting import plot_replay
        return plot_replay(self, **options)


def load_manifest(directory) -> dict:
    """``manifest.json`` of an export folder (ExportError if it is not one)."""
    d = Path(directory)
    if not d.is_dir():
        raise ExportError(f"--verify {str(d)!r} is not a folder")
    p = d / "manifest.json"
    if not p.is_file():
        raise ExportError(f"--verify {str(d)!r} holds no manifest.json: it is not an export "
                          "folder")
    try:
        return json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise ExportError(f"{p}: not valid JSON ({exc})") from None


def find_compiler(compiler: str | None = None) -> str:
    """The C compiler: ``compiler``, else ``$CC``, else ``cc`` (ExportError if absent)."""
    cc = compiler or os.environ.get("CC") or "cc"
    path = shutil.which(cc)
    if path is None:
        raise ExportError(f"no C compiler {cc!r} on this machine (set CC): the port cannot "
                          "be compiled and checked here")
    return path


def _compiler_version(cc: str) -> str:
    try:
        r = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
        return (r.stdout or r.stderr).splitlines()[0].strip()
    except (OSError, IndexError, subprocess.SubprocessError):  # pragma: no cover
        return cc


def _run_cc(args, what: str) -> None:
    r = subprocess.run(args, capture_output=True, text=True, timeout=300)
    if r.returncode != 0 or r.stderr.strip():
        msg = (r.stderr or r.stdout).strip().splitlines()
        raise CompileError(f"{what} does not compile cleanly with {' '.join(CFLAGS)}: "
                           + (" | ".join(msg[:6]) if msg else f"status {r.returncode}"))


class CompileError(ExportError):
    """The generated C does not compile warning-free."""


def compile_library(directory, build_dir, *, manifest: dict, compiler: str | None = None,
                    extra_flags=()) -> Path:
    """Build NAME.c with the verifier's shim into a shared library in ``build_dir``."""
    d = Path(directory)
    name = manifest["name"]
    src = d / f"{name}.c"
    if not src.is_file() or not (d / f"{name}.h").is_file():
        raise ExportError(f"{str(d)!r} holds no {name}.c / {name}.h: verify needs an export "
                          "with --target c")
    cc = find_compiler(compiler)
    b = Path(build_dir)
    shim = b / f"{name}_shim.c"
    shim.write_text(shim_source(name=name, kind=manifest["kind"],
                                n_in=len(manifest["inputs"]), n_out=len(manifest["outputs"])))
    lib = b / f"lib{name}.so"
    _run_cc([cc, *CFLAGS, *extra_flags, "-fPIC", "-shared", f"-I{d}", str(src), str(shim),
             "-o", str(lib), "-lm"], f"{name}.c")
    return lib


def state_structure(manifest: dict, lib) -> type:
    """A ctypes mirror of NAME_state from the manifest's layout, checked
    against sizeof(NAME_state)."""
    real = ctypes.c_float if manifest["precision"] == "single" else ctypes.c_double
    fields = []
    for mname, typ, count in manifest["state"]:
        base = real if typ == "real" else ctypes.c_int32
        if mname == "x":
            count = max(int(manifest["n_states"]), 1)
            fields.append((mname, base * count))
        else:
            fields.append((mname, base if count == 1 else base * count))
    cls = type(f"{manifest['name']}_state", (ctypes.Structure,), {"_fields_": fields})
    size = getattr(lib, f"{manifest['name']}_shim_state_size", None)
    if size is not None:
        size.restype = ctypes.c_size_t
        if size() != ctypes.sizeof(cls):
            raise ExportError(f"state layout mismatch: sizeof({manifest['name']}_state) = "
                              f"{size()} in C, {ctypes.sizeof(cls)} from the manifest")
    return cls


def _bind(lib, name: str):
    dp = ctypes.POINTER(ctypes.c_double)
    run = getattr(lib, f"{name}_shim_run")
    run.argtypes = [ctypes.c_long, dp, dp]
    run.restype = None
    bench = getattr(lib, f"{name}_shim_bench")
    bench.argtypes = [ctypes.c_long, ctypes.c_long, dp, dp]
    bench.restype = ctypes.c_double
    return run, bench


def verify(directory, *, compiler: str | None = None, batches: int = 31,
           steps_per_batch: int = 100_000, run_check: bool = True) -> VerifyReport:
    """Compile, replay, compare and time the export in ``directory``.

    Parameters
    ----------
    directory : path-like
        A folder written by :func:`~piezocantilever.export.export` with the
        ``c`` target.
    compiler : str, optional
        C compiler (default ``$CC`` or ``cc``).
    batches, steps_per_batch : int
        Timing: the median over ``batches`` batches of ``steps_per_batch``
        steps each.
    run_check : bool
        Also build and run ``check.c``.

    Returns
    -------
    VerifyReport
    """
    from .. import __version__
    from .vectors import read_vectors, split_columns
    d = Path(directory)
    man = load_manifest(d)
    name = man["name"]
    vec = d / "test_vectors.csv"
    if not vec.is_file():
        raise ExportError(f"{str(d)!r} holds no test_vectors.csv")
    cols = read_vectors(vec, ["time_s"] + man["inputs"] + man["outputs"])
    X, Y = split_columns(cols, man["inputs"], man["outputs"])
    n = X.shape[0]
    cc = find_compiler(compiler)
    warn = []
    with tempfile.TemporaryDirectory(prefix="pc-verify-") as tmp:
        lib_path = compile_library(d, tmp, manifest=man, compiler=cc)
        lib = ctypes.CDLL(str(lib_path))
        state_structure(man, lib)
        run, bench = _bind(lib, name)
        out = np.zeros_like(Y)
        dp = ctypes.POINTER(ctypes.c_double)
        run(n, X.ctypes.data_as(dp), out.ctypes.data_as(dp))
        per = {}
        for j, c in enumerate(man["outputs"]):
            err = np.abs(out[:, j] - Y[:, j])
            fs = float(np.max(np.abs(Y[:, j])))
            mae = float(np.max(err)) if n else 0.0
            if not np.all(np.isfinite(out[:, j])):
                mae = float("inf")
            per[c] = {"max_abs_error": mae, "full_scale": fs,
                      "max_rel_error": mae / fs if fs > 0 else mae}
        sink = ctypes.c_double(0.0)
        times = []
        for _ in range(max(1, int(batches))):
            ns = bench(int(steps_per_batch), n, X.ctypes.data_as(dp), ctypes.byref(sink))
            times.append(ns / steps_per_batch)
        check = _run_check(d, tmp, man, cc) if run_check else {}
    replay = {"time_s": np.asarray(cols["time_s"], dtype=float)} if "time_s" in cols else {}
    for j, c in enumerate(man["outputs"]):
        replay.update({f"{c}_python": Y[:, j].copy(), f"{c}_c": out[:, j].copy(),
                       f"{c}_error": out[:, j] - Y[:, j]})
    rel = max(v["max_rel_error"] for v in per.values())
    tol = float(man.get("tolerance", 1e-12))
    sp = man.get("single_precision", {})
    if man["precision"] == "single":
        if sp and not sp.get("enough", True):
            warn.append(sp.get("message", "single precision is not enough"))
        if rel > tol:
            warn.append(f"single precision: measured error {rel:.3g} of full scale exceeds "
                        f"{tol:g}")
    cr = check.get("max_rel_error") if check else None
    if cr is not None and not math.isclose(cr, rel, rel_tol=1e-4, abs_tol=1e-300):
        warn.append(f"check.c reports {cr:.6g}, the replay {rel:.6g}")
    return VerifyReport(
        directory=str(d), name=name, kind=man["kind"], estimator=man["estimator"],
        controller=man.get("controller"), precision=man["precision"], samples=int(n),
        max_abs_error=per["force_estimate_n"]["max_abs_error"], max_rel_error=float(rel),
        outputs=per, tolerance=tol, passed=bool(rel <= tol),
        ns_per_step=float(np.median(times)), ns_per_step_batches=[float(t) for t in times],
        check_c=check, single_precision=sp, compiler=_compiler_version(cc),
        cflags=list(CFLAGS), version=__version__, warnings=warn, replay=replay)


_CHECK_LINE = re.compile(r"max relative error ([0-9.eE+-]+|nan|inf)")


def _run_check(d: Path, tmp: str, man: dict, cc: str) -> dict:
    """Build check.c with the port and run it on the vectors."""
    name = man["name"]
    src = d / "check.c"
    if not src.is_file():
        return {"ran": False, "reason": "no check.c"}
    exe = Path(tmp) / "check"
    _run_cc([cc, *CFLAGS, f"-I{d}", str(src), str(d / f"{name}.c"), "-o", str(exe), "-lm"],
            "check.c")
    r = subprocess.run([str(exe), str(d / "test_vectors.csv")], capture_output=True, text=True,
                       timeout=300)
    m = _CHECK_LINE.search(r.stdout)
    return {"ran": True, "status": r.returncode, "output": r.stdout.strip().splitlines(),
            "max_rel_error": float(m.group(1)) if m else None}
