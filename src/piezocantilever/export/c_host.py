"""The host side of an export: the ``check.c`` tool, the verifier's replay
program, and building and running them with this machine's C compiler
(docs/theory.md section 14.7).

Verifying a folder compiles and runs the C code it holds. The replay runs
in a child process (:func:`run_replay`) with a time limit, so a step that
never returns, or a constructor in the folder's C, cannot hang or run
inside the verifier; an interrupt (SIGINT, or SIGTERM through
:func:`piezocantilever.io.outputs.handle_termination`) stops the child.
"""

from __future__ import annotations

import ctypes
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from ..errors import ExportError
from .manifest import inside
from .templates import render

__all__ = ["CFLAGS", "CompileError", "ReplayError", "check_source",
           "find_compiler", "compiler_version", "run_cc", "compile_library", "build_replay",
           "run_replay", "state_structure", "check_state_size", "run_child",
           "REPLAY_TIMEOUT_S"]

CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")
REPLAY_TIMEOUT_S = 120.0  # default time limit of one replay child [s]


class CompileError(ExportError):
    """The generated C does not compile warning-free."""


class ReplayError(ExportError):
    """The replay program failed, crashed or ran past its time limit."""


def _call(template: str, name: str) -> str:
    """The step call of check.c or of the replay (the template file ``template``)."""
    return render(template, name=name, R=f"{name}_real").rstrip("\n")


def check_source(*, name: str, kind: str, inputs, outputs, tolerance: float) -> str:
    """``check.c`` of an export (templates/check.c): ``kind`` "estimator" or
    "controller", ``inputs``/``outputs`` the CSV column names in the step's
    argument order."""
    ins, outs = list(inputs), list(outputs)
    return render("check.c", name=name, n_in=len(ins), n_out=len(outs),
                  tol=repr(float(tolerance)), in_names=", ".join(f'"{c}"' for c in ins),
                  out_names=", ".join(f'"{c}"' for c in outs), call=_call(
                      "call_check_controller.c" if kind == "controller" else
                      "call_check_estimator.c", name))


def find_compiler(compiler: str | None = None) -> str:
    """The C compiler: ``compiler``, else ``$CC``, else ``cc`` (ExportError if absent)."""
    cc = compiler or os.environ.get("CC") or "cc"
    path = shutil.which(cc)
    if path is None:
        raise ExportError(f"no C compiler {cc!r} on this machine (set CC): the port cannot "
                          "be compiled and checked here")
    return path


def compiler_version(cc: str) -> str:
    """The first line of ``cc --version``."""
    try:
        r = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
        return (r.stdout or r.stderr).splitlines()[0].strip()
    except (OSError, IndexError, subprocess.SubprocessError):  # pragma: no cover
        return cc


def run_cc(args, what: str) -> None:
    """Run the compiler; CompileError on a status or any diagnostic."""
    try:
        r = subprocess.run(args, capture_output=True, text=True, timeout=300)
    except subprocess.TimeoutExpired:
        raise CompileError(f"{what}: the compiler ran past 300 s") from None
    if r.returncode != 0 or r.stderr.strip():
        msg = (r.stderr or r.stdout).strip().splitlines()
        raise CompileError(f"{what} does not compile cleanly with {' '.join(CFLAGS)}: "
                           + (" | ".join(msg[:6]) if msg else f"status {r.returncode}"))


def _build(directory, build_dir, manifest: dict, compiler, flags, extra: str, text: str,
           target: str) -> Path:
    """The folder's NAME.c with the file ``extra`` (holding ``text``) built
    into ``target`` in ``build_dir``, with ``flags`` beside :data:`CFLAGS`."""
    d, b, name = Path(directory), Path(build_dir), manifest["name"]
    inside(d, f"{name}.h")
    src = inside(d, f"{name}.c")
    cc = find_compiler(compiler)
    (b / extra).write_text(text)
    run_cc([cc, *CFLAGS, *flags, f"-I{d}", str(src), str(b / extra), "-o", str(b / target),
            "-lm"], f"{name}.c")
    return b / target


def compile_library(directory, build_dir, *, manifest: dict, compiler: str | None = None) -> Path:
    """NAME.c built into a shared library in ``build_dir`` (for software in
    the loop, which calls the step in its own process), with
    ``NAME_shim_state_size``."""
    name = manifest["name"]
    return _build(directory, build_dir, manifest, compiler, ("-fPIC", "-shared"),
                  f"{name}_shim.c", render("state_size.c", name=name), f"lib{name}.so")


def build_replay(directory, build_dir, *, manifest: dict, compiler: str | None = None,
                 extra_flags=()) -> Path:
    """The replay program of the port in ``directory``, built in ``build_dir``."""
    name = manifest["name"]
    text = render("replay.c", name=name, n_in=len(manifest["inputs"]),
                  n_out=len(manifest["outputs"]), call=_call(
                      "call_replay_controller.c" if manifest["kind"] == "controller" else
                      "call_replay_estimator.c", name))
    return _build(directory, build_dir, manifest, compiler, extra_flags, "replay_main.c", text,
                  "replay")


def run_child(args, timeout: float, **options):
    """Run ``args`` in its own session, its CPU time capped just past
    ``timeout`` seconds (so a step that never returns ends even if this
    process is killed before it can stop the child): the completed process,
    or None when it ran past ``timeout`` (it is killed)."""
    import resource  # POSIX only
    cap = int(math.ceil(timeout)) + 1

    def limit() -> None:  # pragma: no cover - runs in the child
        resource.setrlimit(resource.RLIMIT_CPU, (cap, cap + 1))
    try:
        return subprocess.run(args, capture_output=True, text=True, timeout=timeout,
                              start_new_session=True, preexec_fn=limit, **options)
    except subprocess.TimeoutExpired:
        return None


def run_replay(exe, X: np.ndarray, n_out: int, *, batches: int = 0,
               steps_per_batch: int = 1, timeout: float = REPLAY_TIMEOUT_S) -> dict:
    """Replay the rows of ``X`` (n, n_in) through the program ``exe`` in a
    child process: ``outputs`` (n, n_out), ``state_size`` (bytes) and
    ``ns_per_step`` (one figure per timing batch).

    Raises
    ------
    ReplayError
        The child ran past ``timeout`` seconds (it is killed), crashed, or
        returned a failure status.
    """
    exe, X = Path(exe), np.ascontiguousarray(X, dtype=np.float64)
    n = X.shape[0]
    fin, fout = exe.parent / "replay_in.bin", exe.parent / "replay_out.bin"
    X.tofile(fin)
    r = run_child([str(exe), str(fin), str(n), str(fout), str(int(batches)),
                   str(int(steps_per_batch))], timeout, cwd=exe.parent)
    if r is None:
        raise ReplayError(f"the replay of {n} samples ran past its time limit of {timeout:g} s "
                          "(a step that does not return?): stopped")
    if r.returncode != 0:
        why = f"signal {-r.returncode}" if r.returncode < 0 else f"status {r.returncode}"
        err = r.stderr.strip().splitlines()
        raise ReplayError(f"the replay program failed ({why})" + (f": {err[-1]}" if err else ""))
    out = np.fromfile(fout, dtype=np.float64)
    if out.size != n * n_out:
        raise ReplayError(f"the replay wrote {out.size} values, expected {n * n_out}")
    lines = [ln.partition(" ") for ln in r.stdout.splitlines()]
    size = [int(v) for k, _, v in lines if k == "state_size"]
    return {"outputs": out.reshape(n, n_out), "state_size": size[-1] if size else None,
            "ns_per_step": [float(v) for k, _, v in lines if k == "ns"]}


def state_structure(manifest: dict, lib=None) -> type:
    """A ctypes mirror of NAME_state from the manifest's layout; checked
    against sizeof(NAME_state) of ``lib`` when given."""
    real = ctypes.c_float if manifest["precision"] == "single" else ctypes.c_double
    fields = []
    for mname, typ, count in manifest["state"]:
        base = real if typ == "real" else ctypes.c_int32
        count = max(int(manifest["n_states"]), 1) if mname == "x" else count
        fields.append((mname, base * count if mname == "x" or count != 1 else base))
    cls = type(f"{manifest['name']}_state", (ctypes.Structure,), {"_fields_": fields})
    size = getattr(lib, f"{manifest['name']}_shim_state_size", None) if lib else None
    if size is not None:
        size.restype = ctypes.c_size_t
        check_state_size(manifest, cls, size())
    return cls


def check_state_size(manifest: dict, cls, size: int | None) -> None:
    """ExportError unless the C struct has the size of the manifest's layout."""
    if size != ctypes.sizeof(cls):
        raise ExportError(f"state layout mismatch: sizeof({manifest['name']}_state) = "
                          f"{size} in C, {ctypes.sizeof(cls)} from the manifest")
