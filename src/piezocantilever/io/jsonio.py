"""Strict JSON (RFC 8259) for every ``--json`` output and JSON file.

:func:`to_jsonable` turns numpy scalars and arrays, complex numbers
(``{"real": x, "imag": y}``), paths, tuples and dataclasses into plain
JSON types. A value that is not finite (NaN, inf) has no JSON form: it
becomes ``null``, and :func:`document` lists where in ``non_finite`` (a
named flag beside the value, never ``NaN`` in the text).

Every document carries ``version``: the package version and, where the
package runs from a git checkout, the source commit.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
from functools import lru_cache
from pathlib import Path, PurePath
from typing import Any

import numpy as np

__all__ = ["to_jsonable", "dumps", "document", "version_info"]


def to_jsonable(obj: Any, *, _path: str = "", _bad: list | None = None) -> Any:
    """A copy of ``obj`` made of dict, list, str, int, float, bool and None. Non-finite floats
    become None; when ``_bad`` is a list, their key paths (``"metrics.rms_error_n"``) are
    appended to it."""
    def walk(o, path):
        if isinstance(o, (str, bool)) or o is None:
            return o
        if isinstance(o, (int, np.integer, np.bool_)):
            return bool(o) if isinstance(o, np.bool_) else int(o)
        if isinstance(o, (float, np.floating)):
            v = float(o)
            if math.isfinite(v):
                return v
            if _bad is not None:
                _bad.append(path or "value")
            return None
        if isinstance(o, (complex, np.complexfloating)):
            return {"real": walk(o.real, f"{path}.real"), "imag": walk(o.imag, f"{path}.imag")}
        if isinstance(o, np.ndarray):
            return walk(o.tolist(), path)
        if isinstance(o, dict):
            return {str(k): walk(v, f"{path}.{k}" if path else str(k)) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [walk(v, f"{path}[{i}]") for i, v in enumerate(o)]
        if isinstance(o, PurePath):
            return str(o)
        if dataclasses.is_dataclass(o) and not isinstance(o, type):
            return walk({f.name: getattr(o, f.name) for f in dataclasses.fields(o)}, path)
        if hasattr(o, "to_dict"):
            return walk(o.to_dict(), path)
        raise TypeError(f"{type(o).__name__} at {path or 'top level'} has no JSON form")

    return walk(obj, _path)


def dumps(obj: Any, *, indent: int | None = None) -> str:
    """Strict JSON text of ``obj`` (non-finite values as null)."""
    return json.dumps(to_jsonable(obj), indent=indent, allow_nan=False)


def document(body: dict, *, config: dict | None = None) -> dict:
    """``body`` with ``version`` (and ``config`` when given) added, made strict. A non-finite
    number anywhere becomes null and its key path is listed in ``non_finite``."""
    bad: list[str] = []
    out = to_jsonable(dict(body), _bad=bad)
    out.setdefault("version", version_info())
    if config is not None:
        out.setdefault("config", to_jsonable(config))
    if bad:
        out["non_finite"] = sorted(set(out.get("non_finite", [])) | set(bad))
    return out


@lru_cache(maxsize=1)
def version_info() -> dict:
    """``{"package": "X.Y.Z", "commit": "<sha>" or None}``."""
    from .. import __version__
    return {"package": __version__, "commit": _source_commit()}


def _source_commit() -> str | None:
    """The commit of the checkout this package runs from, if it runs from one."""
    package = Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(["git", "-C", str(package), "rev-parse", "--show-toplevel", "HEAD"],
                             capture_output=True, text=True, timeout=2)
    except (OSError, subprocess.SubprocessError):
        return None
    lines = out.stdout.split()
    if out.returncode != 0 or len(lines) != 2 or len(lines[1]) != 40:
        return None
    # only the project's own checkout, not a repository that happens to hold an install
    return lines[1] if Path(lines[0]).resolve() / "src" / "piezocantilever" == package else None
