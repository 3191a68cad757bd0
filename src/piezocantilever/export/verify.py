"""Checking an export folder on this machine (docs/theory.md section 14.7).

:func:`verify` reads the folder, untrusted input, only through
:func:`~piezocantilever.export.manifest.load_manifest` and takes the
tolerances from the code. It builds the replay program (:mod:`.c_host`)
with the system C compiler and :data:`~piezocantilever.export.c_host.CFLAGS`,
compares every replayed output with the Python reference of
``test_vectors.csv`` (absolute error, and relative to the output's full
scale), runs the folder's ``check.c`` on the same vectors, and times the
step (batches of calls timed inside C, the median, in ns per step). The
folder is only read; everything is built in a temporary folder.
"""

from __future__ import annotations

import math
import re
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..results import Result
from .c_host import (CFLAGS, REPLAY_TIMEOUT_S, CompileError, build_replay, check_source,
                     check_state_size, compiler_version, find_compiler, run_cc, run_child,
                     run_replay, state_structure)
from .manifest import MANIFEST, VECTORS, inside, load_manifest, tolerance_for
from .realization import ExportError
from .vectors import read_vectors
from .writer import unit_of

__all__ = ["verify", "VerifyReport", "CFLAGS", "CompileError", "load_manifest"]

_CHECK_LINE = re.compile(r"max relative error ([0-9.eE+-]+|nan|inf)")
_CHECK_AGREEMENT = 1e-3  # check.c and the replay compute the same numbers: relative


@dataclass(frozen=True)
class VerifyReport(Result):
    """The outcome of :func:`verify`."""

    directory: str
    name: str
    kind: str
    estimator: str
    controller: str | None
    precision: str
    samples: int
    max_abs_error: float  # of the force estimate [N]
    max_rel_error: float  # the largest error relative to full scale over all outputs
    outputs: dict  # per output: max_abs_error (in its unit), full_scale, max_rel_error
    tolerance: float  # the documented one of the precision (theory 14.7)
    passed: bool  # max_rel_error <= tolerance and check.c passed (when run)
    ns_per_step: float  # the median time of one step [ns]
    ns_per_step_batches: list
    check_c: dict
    single_precision: dict
    compiler: str
    cflags: list
    version: str
    warnings: list = field(default_factory=list)
    failures: list = field(default_factory=list)  # why it did not pass, one line each
    replay: dict = field(default_factory=dict, repr=False)  # column -> array, see columns()

    def to_dict(self) -> dict:
        # the package version goes in as the JSON documents carry it
        # (io.jsonio.document), with the source commit
        return {k: v for k, v in asdict(self).items() if k not in ("replay", "version")}

    def columns(self) -> dict:
        """The replayed record: ``time_s``, and per output ``<name>_python``
        (the test vector), ``<name>_c`` (the compiled step) and
        ``<name>_error`` (C minus Python)."""
        return dict(self.replay)

    def column_units(self) -> dict:
        return {c: unit_of(c.rsplit("_", 1)[0]) if c != "time_s" else "s"
                for c in self.replay}

    def plot(self, **options):
        from ..plotting import plot_replay
        return plot_replay(self, **options)


def _errors(out: np.ndarray, Y: np.ndarray, names) -> dict:
    """Per output: largest absolute error, full scale, relative error."""
    per = {}
    for j, c in enumerate(names):
        err = np.abs(out[:, j] - Y[:, j])
        ref_ok = np.isfinite(Y[:, j])
        fs = float(np.max(np.abs(Y[ref_ok, j]))) if ref_ok.any() else 0.0
        # NaN where the reference is finite (or the reverse) is an infinite error
        bad = np.isfinite(out[:, j]) != ref_ok
        mae = float("inf") if bad.any() else float(np.max(err[ref_ok], initial=0.0))
        per[c] = {"max_abs_error": mae, "full_scale": fs,
                  "max_rel_error": mae / fs if fs > 0 else mae}
    return per


def verify(directory, *, compiler: str | None = None, batches: int = 31,
           steps_per_batch: int = 100_000, run_check: bool = True,
           timeout: float = REPLAY_TIMEOUT_S) -> VerifyReport:
    """Compile, replay, compare and time the export in ``directory``
    (module docstring).

    Parameters
    ----------
    directory : path-like
        A folder written by :func:`~piezocantilever.export.export` with the
        ``c`` target. Its C code is compiled and run (in a child process).
    compiler : str, optional
        C compiler (default ``$CC`` or ``cc``).
    batches, steps_per_batch : int
        Timing: the median over ``batches`` batches of ``steps_per_batch``
        steps each.
    run_check : bool
        Also build and run ``check.c``.
    timeout : float
        Time limit of each child (the replay, check.c) [s].

    Returns
    -------
    VerifyReport
    """
    d = Path(directory)
    man = load_manifest(d)
    if "c" not in man["targets"]:
        raise ExportError(f"{str(d)!r} holds no C port (targets {man['targets']}): verify "
                          "needs an export with --target c")
    cols = read_vectors(inside(d, VECTORS), ["time_s"] + man["inputs"] + man["outputs"])
    X, Y = (np.column_stack([np.asarray(cols[c], float) for c in man[k]])
            for k in ("inputs", "outputs"))
    cc = find_compiler(compiler)
    tol = tolerance_for(man["precision"])
    with tempfile.TemporaryDirectory(prefix="pc-verify-") as tmp:
        exe = build_replay(d, tmp, manifest=man, compiler=cc)
        rep = run_replay(exe, X, Y.shape[1], batches=max(1, int(batches)),
                         steps_per_batch=max(1, int(steps_per_batch)), timeout=timeout)
        check_state_size(man, state_structure(man), rep["state_size"])
        check = _run_check(d, tmp, man, cc, tol, timeout) if run_check else {}
    out = rep["outputs"]
    per = _errors(out, Y, man["outputs"])
    rel = max(v["max_rel_error"] for v in per.values())
    sp = man.get("single_precision") if isinstance(man.get("single_precision"), dict) else {}
    warn, fail = _verdict(man, sp, check, rel, tol)
    replay = {"time_s": np.asarray(cols["time_s"], dtype=float)}
    for j, c in enumerate(man["outputs"]):
        replay.update({f"{c}_python": Y[:, j].copy(), f"{c}_c": out[:, j].copy(),
                       f"{c}_error": out[:, j] - Y[:, j]})
    times = rep["ns_per_step"] or [math.nan]
    return VerifyReport(
        directory=str(d), name=man["name"], kind=man["kind"],
        estimator=str(man.get("estimator")), controller=man.get("controller"),
        precision=man["precision"], samples=int(X.shape[0]),
        max_abs_error=per["force_estimate_n"]["max_abs_error"], max_rel_error=float(rel),
        outputs=per, tolerance=tol, passed=not fail,
        ns_per_step=float(np.median(times)), ns_per_step_batches=[float(t) for t in times],
        check_c=check, single_precision=sp, compiler=compiler_version(cc),
        cflags=list(CFLAGS), version=__version__, warnings=warn, failures=fail,
        replay=replay)


def _verdict(man: dict, sp: dict, check: dict, rel: float, tol: float) -> tuple[list, list]:
    """(warnings, failures) of a verification: the tolerance, check.c, and the
    test record's length (theory 14.7): a single-precision port whose
    criterion predicts too large an error passes only on a record long
    enough to show it."""
    warn, fail = [], []
    if man.get("tolerance") != tol:
        warn.append(f"{MANIFEST} states a tolerance of {man.get('tolerance')!r}; the "
                    f"documented {tol:g} of full scale is applied")
    if not rel <= tol:
        fail.append(f"the port's error {rel:.3g} of full scale exceeds the tolerance {tol:g}")
    fail += _check_failures(check, rel)
    rec = man.get("record") if isinstance(man.get("record"), dict) else {}
    covers = rec.get("covers_slowest_pole") is True
    if not covers:
        warn.append(str(rec.get("message", "the manifest does not state that the test record "
                                           "covers the slowest pole")))
    if man["precision"] == "single" and sp.get("enough") is not True:
        msg = str(sp.get("message", "no criterion of single precision in the manifest"))
        if covers:
            warn.append(msg)
        else:
            fail.append("single precision is not established: " + msg + "; and the test "
                        "record is too short to show the error")
    if check and not check.get("ran"):
        warn.append(f"check.c did not run: {check.get('reason')}")
    if check.get("as_generated") is False:
        warn.append("check.c differs from the one this version generates for the manifest")
    return warn, fail


def _check_failures(check: dict, rel: float) -> list[str]:
    """Why the check.c run fails the verification (empty when it passed)."""
    if not check.get("ran"):
        return []  # not asked for, or no check.c in the folder (said in the warnings)
    if check.get("status") is None:
        return [f"check.c {check.get('reason', 'did not finish')}"]
    if check.get("status") != 0:
        return [f"check.c failed (exit status {check.get('status')})"]
    cr = check.get("max_rel_error")
    if cr is None:
        return ["check.c printed no 'max relative error' line"]
    if not math.isclose(cr, rel, rel_tol=_CHECK_AGREEMENT, abs_tol=1e-300):
        return [f"check.c reports an error of {cr:.6g}, the replay {rel:.6g}"]
    return []


def _run_check(d: Path, tmp: str, man: dict, cc: str, tol: float, timeout: float) -> dict:
    """Build the folder's check.c with the port and run it on the vectors,
    with the documented tolerance as its argument."""
    name = man["name"]
    if not (d / "check.c").exists():
        return {"ran": False, "reason": "no check.c in the folder"}
    src = inside(d, "check.c")
    exe = Path(tmp) / "check"
    run_cc([cc, *CFLAGS, f"-I{d}", str(src), str(inside(d, f"{name}.c")), "-o", str(exe),
            "-lm"], "check.c")
    r = run_child([str(exe), str(inside(d, VECTORS)), repr(tol)], timeout)
    if r is None:
        return {"ran": True, "status": None, "output": [],
                "max_rel_error": None, "reason": f"ran past {timeout:g} s"}
    m = _CHECK_LINE.search(r.stdout)
    same = src.read_text(errors="replace") == check_source(
        name=name, kind=man["kind"], inputs=man["inputs"], outputs=man["outputs"],
        tolerance=tol)
    return {"ran": True, "status": r.returncode, "output": r.stdout.strip().splitlines()[-20:],
            "max_rel_error": float(m.group(1)) if m else None, "as_generated": same}
