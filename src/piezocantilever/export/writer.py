"""Writing an export folder, all or nothing (docs/theory.md section 14).

One call of :func:`export` writes, for ``name`` = NAME:

``c``
    ``NAME.h``, ``NAME.c`` (the port, :mod:`.c_code`) and ``check.c`` (the
    host tool that replays the vectors);
``json``
    ``NAME.json``: every constant and matrix with its name, shape, unit
    and meaning, the sample rate, the hold assumptions, the state layout,
    the criterion for single precision, the version of piezocantilever and
    the sensor configuration that produced them; strict JSON (no NaN or
    Infinity);
``mat``
    ``NAME.mat``: the same matrices as MATLAB variables (``scipy.io.savemat``),
    their units and meanings as structs, and the JSON document as text;

and always ``test_vectors.csv`` (:mod:`.vectors`; its length spans the
slowest pole, :func:`~piezocantilever.export.vectors.record_length`) and
``manifest.json`` (what :func:`~piezocantilever.export.verify.verify` needs:
name, kind, precision, columns, targets, version, the record's length; read
back by :mod:`.manifest`). The manifest's ``warnings`` say what the user must
be told (:func:`export_warnings`, docs/theory.md section 14.7).

Every file is first written to a temporary folder beside ``out``; only when
all of them succeeded are they moved into place (the folder renamed when
``out`` does not exist yet, else each file replaced), so a failing run
leaves an existing folder as it was. No file of ``inputs`` (the sensor
configuration) is ever written over.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..config import sensor_to_dict
from ..io.jsonio import to_jsonable
from ..results import Result
from .c_code import generate, state_members
from .c_host import check_source
from .manifest import (FORMAT, FORMAT_VERSION, MANIFEST, VECTORS, check_name, step_columns,
                       tolerance_for)
from .realization import Design, ExportError
from .vectors import record, record_length, write_vectors

__all__ = ["export", "ExportResult", "document", "TARGETS", "unit_of", "export_warnings"]

TARGETS = ("c", "json", "mat")


@dataclass(frozen=True)
class ExportResult(Result):
    """What :func:`export` wrote: the folder, its files, the manifest, and
    the test record (``test_vectors.csv``) as ``vectors``."""

    out: Path
    files: tuple[str, ...]
    manifest: dict
    vectors: dict = field(default_factory=dict, repr=False)

    def to_dict(self) -> dict:
        return {"out": str(self.out), "files": list(self.files), **self.manifest}

    def columns(self) -> dict:
        """The test record: time, the inputs and the Python outputs."""
        return dict(self.vectors)

    def column_units(self) -> dict:
        return {c: unit_of(c) for c in self.vectors}

    def plot(self, **options):
        from ..plotting import plot_test_record
        return plot_test_record(self.vectors, name=self.manifest.get("name", ""), **options)


def unit_of(column: str) -> str:
    for suffix, unit in (("_n_per_s2", "N/s^2"), ("_n_per_s", "N/s"), ("_m_per_s2", "m/s^2"),
                         ("_n", "N"), ("_m", "m"), ("_v", "V"), ("_s", "s")):
        if column.endswith(suffix):
            return unit
    return ""


def document(design: Design, *, name: str, precision: str, source: str = "") -> dict:
    """The JSON document of ``design`` (module docstring); strict-JSON ready."""
    ins, outs = ([{"name": c, "unit": unit_of(c), "meaning": m} for c, m in cols]
                 for cols in step_columns(design.kind, design.base_input))
    info = design.info
    return to_jsonable({
        "format": FORMAT, "format_version": FORMAT_VERSION,
        "piezocantilever_version": __version__, "name": name, "kind": design.kind,
        "estimator": design.estimator, "controller": design.controller,
        "precision": precision, "sample_rate_hz": design.rate_hz, "sample_time_s": design.dt,
        "realization": design.form, "prediction_step": design.predictor,
        "base_input": design.base_input, "n_states": design.n_states,
        "inputs": ins, "outputs": outs,
        "state": [{"name": n, "type": t, "count": c, "meaning": m}
                  for t, n, c, m in state_members(design)],
        "constants": {c.name: c.to_dict() for c in design.constants},
        "matrices": {c.name: c.to_dict() for c in design.extra},
        "hold_assumptions": info.get("hold_assumptions", {}),
        "single_precision": info.get("single_precision", {}),
        "configuration": {"source": source, "sensor": to_jsonable(sensor_to_dict(design.sensor)),
                          "options": to_jsonable(design.options)},
        "description": {k: v for k, v in info.items()
                        if k not in ("hold_assumptions", "single_precision")}})


_HEAD = ("format", "format_version", "piezocantilever_version", "name", "kind", "estimator",
         "controller", "precision")  # the fields the document and the manifest start with


def _manifest(doc: dict, *, targets, files, full_scale: dict) -> dict:
    """The manifest of an export (what :func:`~.manifest.load_manifest` reads back)."""
    return {**{k: doc[k] for k in _HEAD}, "targets": list(targets),
            **{k: doc[k] for k in ("sample_rate_hz", "base_input", "realization", "n_states")},
            "inputs": [c["name"] for c in doc["inputs"]],
            "outputs": [c["name"] for c in doc["outputs"]],
            "state": [[m["name"], m["type"], m["count"]] for m in doc["state"]],
            "full_scale": full_scale, "tolerance": tolerance_for(doc["precision"]),
            "record": doc["test_record"], "single_precision": doc["single_precision"],
            "warnings": doc["warnings"],
            "files": list(files), "configuration": doc["configuration"]}


def _mat_dict(design: Design, doc: dict) -> dict:
    """Variables of NAME.mat: each matrix, its units and meanings, the JSON text."""
    cs = design.constants + design.extra
    return {**{c.name: np.atleast_2d(c.value) for c in cs},
            "units": {c.name: c.unit for c in cs}, "meanings": {c.name: c.meaning for c in cs},
            "sample_time_s": design.dt, "sample_rate_hz": design.rate_hz, "name": doc["name"],
            "kind": design.kind, "estimator": design.estimator,
            "controller": design.controller or "", "realization": design.form,
            "precision": doc["precision"],
            "piezocantilever_version": doc["piezocantilever_version"],
            "document_json": json.dumps(doc, allow_nan=False)}


def _same(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve()
    except OSError:  # pragma: no cover
        return False


def _plan(*, out, targets, precision: str, name: str, inputs) -> tuple[Path, tuple, list]:
    """(out, targets, files) of an export after every refusal (one line each)."""
    check_name(name)
    targets = tuple(dict.fromkeys(targets))
    if not targets or any(t not in TARGETS for t in targets):
        raise ExportError(f"--target {','.join(targets) or '(none)'}: each target must be one "
                          f"of {list(TARGETS)}")
    if precision not in ("double", "single"):
        raise ExportError(f"--precision {precision!r} must be 'double' or 'single'")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ExportError(f"--out {str(out)!r} exists and is not a folder")
    per = {"c": [f"{name}.h", f"{name}.c", "check.c"], "json": [f"{name}.json"],
           "mat": [f"{name}.mat"]}
    files = [VECTORS, MANIFEST] + [f for t in TARGETS if t in targets for f in per[t]]
    for p in map(Path, inputs):
        if _same(p, out):
            raise ExportError(f"--out {str(out)!r} is the input {str(p)!r}: it would be "
                              "overwritten")
        for f in files:
            if _same(p, out / f):
                raise ExportError(f"the export would overwrite the input {str(p)!r} (it is "
                                  f"{f} of --out {str(out)!r})")
    return out, targets, files


def export_warnings(design: Design, *, precision: str, record_info: dict) -> list[str]:
    """What the user must be told about an export (theory 14.7): the design's
    own warnings, single precision that the criterion declares not enough,
    and a test record too short for the slowest pole."""
    warn = list(design.info.get("warnings", []))
    sp = design.info.get("single_precision", {})
    if precision == "single" and sp and not sp.get("enough", True):
        warn.append(sp["message"])
    if not record_info["covers_slowest_pole"]:
        warn.append(record_info["message"])
    return list(dict.fromkeys(warn))


def _write_targets(stage: Path, design: Design, doc: dict, *, targets, name: str,
                   precision: str, source: str) -> None:
    if "c" in targets:
        src = generate(design, name=name, precision=precision, version=__version__,
                       provenance=f"Sensor: {source}." if source else "")
        (stage / f"{name}.h").write_text(src.header)
        (stage / f"{name}.c").write_text(src.source)
        (stage / "check.c").write_text(check_source(
            name=name, kind=design.kind, inputs=[c["name"] for c in doc["inputs"]],
            outputs=[c["name"] for c in doc["outputs"]], tolerance=tolerance_for(precision)))
    if "json" in targets:
        (stage / f"{name}.json").write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
    if "mat" in targets:
        import scipy.io
        scipy.io.savemat(stage / f"{name}.mat", _mat_dict(design, doc), do_compression=True)


def export(design: Design, *, out, targets=("c",), precision: str = "double",
           name: str = "pc_force", inputs=(), source: str = "",
           n_samples: int | None = None) -> ExportResult:
    """Write the export of ``design`` into the folder ``out``.

    Parameters
    ----------
    design : Design
        From :func:`~piezocantilever.export.design_estimator` or
        :func:`~piezocantilever.export.design_controller`.
    out : path-like
        Folder to write (created, or its files replaced; module docstring).
    targets : sequence of {"c", "json", "mat"}
    precision : {"double", "single"}
        Arithmetic of the C port (the JSON and MAT matrices are float64).
    name : str
        A C identifier that prefixes the generated symbols and names the
        files (:func:`~piezocantilever.export.manifest.check_name`).
    inputs : sequence of path-like
        Files the export read (the sensor configuration): never overwritten.
    source : str
        Where the sensor came from, for the provenance (``"preset prc400"``,
        a file name).
    n_samples : int, optional
        Length of the test record (default
        :func:`~piezocantilever.export.vectors.record_length`, theory 14.7).

    Returns
    -------
    ExportResult
        Its manifest's ``warnings`` list what the user must be told.
    """
    out, targets, files = _plan(out=out, targets=targets, precision=precision, name=name,
                                inputs=inputs)
    rec_info = record_length(design, n=n_samples)
    doc = document(design, name=name, precision=precision, source=source)
    doc["test_record"] = rec_info
    doc["warnings"] = export_warnings(design, precision=precision, record_info=rec_info)
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".part", dir=out.parent))
    try:
        cols = record(design, n=rec_info["samples"])
        write_vectors(stage / VECTORS, cols)
        _write_targets(stage, design, doc, targets=targets, name=name, precision=precision,
                       source=source)
        manifest = _manifest(doc, targets=targets, files=files, full_scale={
            c["name"]: float(np.max(np.abs(cols[c["name"]]))) for c in doc["outputs"]})
        (stage / MANIFEST).write_text(json.dumps(manifest, indent=1, allow_nan=False) + "\n")
        _move_into_place(stage, out, files)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return ExportResult(out=out, files=tuple(files), manifest=manifest, vectors=cols)


def _move_into_place(stage: Path, out: Path, files) -> None:
    """Rename the staged folder to ``out``, or replace ``out``'s files one by one."""
    if not out.exists():
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(stage, 0o777 & ~umask)  # mkdtemp makes it private
        with contextlib.suppress(OSError):
            os.rename(stage, out)
            return
    out.mkdir(parents=True, exist_ok=True)
    for f in files:
        os.replace(stage / f, out / f)
    shutil.rmtree(stage, ignore_errors=True)
