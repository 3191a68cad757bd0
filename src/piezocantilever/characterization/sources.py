"""The files of a batch and the ids of their curves (docs/theory.md section 18.1).

``--data`` is a folder (its record files, sorted by name), a glob pattern
(``maps/*.jpk-force-map``, ``run*/**/*.csv``; sorted) or one file; a curve's
id is ``FILE:INDEX``, the file relative to the data root, and with the
file's fingerprint (size and modification time) keys a resumed run.
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import IdentificationError, OutputError
from .reading import AFM_SUFFIXES, CURVE_SUFFIXES

__all__ = ["Sources", "list_sources", "find_sources", "curve_id", "fingerprint",
           "options_hash", "refuse_out_inside"]

_GLOB_CHARS = "*?["


@dataclass(frozen=True)
class Sources:
    """The record files of one ``--data``."""

    root: Path  # the folder that file ids are relative to
    files: tuple  # the files (Path), sorted by their id
    single: bool = False  # --data named one file (not a folder or a pattern)

    def name(self, path: Path) -> str:
        """The file's id: its path relative to :attr:`root`, with ``/``."""
        return Path(path).relative_to(self.root).as_posix()


def _is_record(p: Path) -> bool:
    return (p.is_file() and not p.name.startswith(".")
            and p.suffix.lower() in CURVE_SUFFIXES + AFM_SUFFIXES)


def find_sources(path) -> Sources:
    """The :class:`Sources` of ``--data`` (module docstring)."""
    text = os.fspath(path)
    p = Path(text)
    if p.is_dir():
        files = sorted(q for q in p.iterdir() if _is_record(q))
        if not files:
            raise IdentificationError(f"folder {text!r} holds no records ("
                                      f"{', '.join(CURVE_SUFFIXES + AFM_SUFFIXES)})")
        return Sources(root=p, files=tuple(files))
    if p.is_file():
        return Sources(root=p.parent, files=(p,), single=True)
    if any(c in text for c in _GLOB_CHARS):
        files = sorted(Path(q) for q in glob.glob(text, recursive=True) if _is_record(Path(q)))
        if not files:
            raise IdentificationError(f"--data pattern {text!r} matches no record files")
        fixed = [part for part in Path(text).parts]
        cut = next(i for i, part in enumerate(fixed) if any(c in part for c in _GLOB_CHARS))
        root = Path(*fixed[:cut]) if cut else Path(".")
        return Sources(root=root, files=tuple(files))
    raise IdentificationError(f"--data {text!r} is neither a file, a folder nor a pattern "
                              "that matches files")


def list_sources(path) -> list[Path]:
    """The record files of a folder or pattern (sorted), or the file itself."""
    return list(find_sources(path).files)


def curve_id(file_name: str, index: int) -> str:
    """``FILE:INDEX`` (module docstring)."""
    return f"{file_name}:{int(index)}"


def fingerprint(path: Path) -> str:
    """``SIZE:MTIME_NS`` of a file: a resumed run redoes the curves of a file
    whose fingerprint changed."""
    st = os.stat(path)
    return f"{st.st_size}:{st.st_mtime_ns}"


def options_hash(settings: dict) -> str:
    """A short hash of the settings that change a curve's result (fit
    options, reading and force options): a resumed run must have the same."""
    text = json.dumps(settings, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def refuse_out_inside(sources: Sources, out, *, flag: str = "--out") -> None:
    """Refuse an output folder that is, or lies inside, the data folder (for
    one file: that is its own folder): the next run over the folder would
    read the outputs as records."""
    data = Path(os.path.realpath(sources.root))
    o = Path(os.path.realpath(out))
    if o == data or (not sources.single and data in o.parents):
        raise OutputError(f"{flag} {os.fspath(out)!r} lies inside the data folder "
                          f"{os.fspath(sources.root)!r}; the next run over that folder would "
                          "read the outputs as records: give a folder outside it")
