"""File output that is never left half-written, and CSV input checks.

Every writer goes through :func:`atomic_write`: the data are written to a
temporary file in the target folder and moved over the target with
:func:`os.replace`, which is atomic on POSIX and Windows.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Iterator, Mapping, Sequence

import numpy as np

__all__ = ["atomic_write", "atomic_write_text", "write_csv", "write_json", "read_csv",
           "to_frame"]


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w") -> Iterator[io.IOBase]:
    """Open a temporary file beside ``path``; on success move it over ``path``.

    On an exception the temporary file is removed and ``path`` is untouched.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    # mkstemp makes the file private (0600); give it the permissions open() would
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    with atomic_write(path) as fh:
        fh.write(text)
    return Path(path)


def write_csv(path: str | os.PathLike, columns: Mapping[str, Sequence[float]], *,
              comments: Sequence[str] = ()) -> Path:
    """Write equal-length columns as CSV with a header row, atomically.

    ``comments`` become leading ``#`` lines (units, provenance).
    """
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names]) \
        if names else np.zeros((0, 0))
    with atomic_write(path) as fh:
        for c in comments:
            fh.write(f"# {c}\n")
        fh.write(",".join(names) + "\n")
        np.savetxt(fh, data, delimiter=",", fmt="%.12g")
    return Path(path)


def write_json(path: str | os.PathLike, obj) -> Path:
    """Write ``obj`` as indented JSON, atomically."""
    return atomic_write_text(path, json.dumps(obj, indent=2, default=_jsonable) + "\n")


def _jsonable(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")


class CSVError(ValueError):
    """A CSV input file that cannot be used."""


def read_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a CSV with a header row into float columns ('#' lines skipped).

    Empty cells and 'nan' become NaN; the caller decides what NaN means.
    """
    p = Path(path)
    if not p.is_file():
        raise CSVError(f"CSV file {str(p)!r} does not exist")
    lines = [ln for ln in p.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise CSVError(f"CSV file {str(p)!r} is empty")
    header = [h.strip() for h in lines[0].split(",")]
    if len(set(header)) != len(header):
        raise CSVError(f"{p}: duplicate column names in header {header}")
    if len(lines) < 2:
        raise CSVError(f"{p}: has a header but no data rows")
    rows = []
    for i, ln in enumerate(lines[1:], start=2):
        cells = [c.strip() for c in ln.split(",")]
        if len(cells) != len(header):
            raise CSVError(f"{p}: data row {i - 1} has {len(cells)} cells, the header "
                           f"has {len(header)}")
        try:
            rows.append([float(c) if c else float("nan") for c in cells])
        except ValueError:
            raise CSVError(f"{p}: data row {i - 1} holds a value that is not a number: "
                           f"{ln!r}") from None
    arr = np.array(rows, dtype=float)
    return {h: arr[:, j] for j, h in enumerate(header)}


def to_frame(columns: Mapping[str, np.ndarray]):
    """Named columns as a ``pandas.DataFrame`` (pandas is an optional extra)."""
    try:
        import pandas as pd
    except ImportError:  # pragma: no cover
        raise ImportError("a DataFrame needs pandas (pip install 'piezocantilever[frame]'); "
                          "columns() gives the same data as a dict") from None
    return pd.DataFrame(dict(columns))
