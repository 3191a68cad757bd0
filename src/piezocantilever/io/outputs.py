"""The output policy: no run destroys a file the user did not ask to be written.

A command declares every output before it computes anything
(:class:`Outputs`), and writes them in one :meth:`Outputs.transaction`:

* An output that is also an input (same file after resolving links), or
  that two flags name twice, is refused.
* A regular file is written to a staged file beside it and moved over it
  (:func:`os.replace`, atomic on POSIX and Windows) only when the whole run
  has succeeded; a failed or interrupted run (SIGINT, SIGTERM) removes what
  it staged and leaves every earlier output exactly as it was.
* A symbolic link is followed: its target is replaced, the link kept.
* A character device (``/dev/null``) is written through, never replaced; a
  FIFO, socket or block device is refused (writing to a FIFO with no reader
  would hang).
* A read-only file, a folder given as a file name, a file given as a folder,
  a parent that is a file, an unwritable folder, an empty or overlong name,
  a wrong suffix: each is refused up front with a one-line
  :class:`~piezocantilever.errors.OutputError` that names the flag and the
  path.
* A folder output is staged as a whole and its files are moved in together.
* Sidecars are named after their data file (``o.npy`` -> ``o.npy.json``).

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> outs = Outputs()
>>> target = outs.file(d / "a.txt", flag="--out")
>>> with outs.transaction() as tx:
...     _ = tx.write_text(target, "hello")
>>> (d / "a.txt").read_text()
'hello'
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator, Mapping, Sequence

from ..errors import OutputError
from .jsonio import document, dumps
from .naming import sidecar_path
from .tables import write_csv as write_csv_file

__all__ = ["Outputs", "Transaction", "Terminated", "atomic_write", "handle_termination",
           "NAME_MAX"]

NAME_MAX = 255  # bytes in one path component (POSIX NAME_MAX of common file systems)
PATH_MAX = 4096
_SPACE_MARGIN = 64 * 2 ** 20  # bytes kept free beyond a stream's estimate


class Terminated(BaseException):
    """SIGTERM, turned into an exception so that staged files are removed."""


def handle_termination() -> None:
    """Make SIGTERM unwind like SIGINT (staged outputs are then removed)."""
    def _raise(*_):  # pragma: no cover - exercised through a subprocess
        raise Terminated()
    with contextlib.suppress(ValueError):  # not in the main thread: leave it
        signal.signal(signal.SIGTERM, _raise)


def _real(path: Path) -> Path:
    return Path(os.path.realpath(path))


def _existing_ancestor(path: Path) -> Path:
    p = path.parent
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


@dataclass
class _Target:
    kind: str  # "file", "device" or "folder"
    flag: str
    shown: str  # the path as the user wrote it
    path: Path  # resolved


class Outputs:
    """The outputs of one run, checked before computing (module docstring);
    none of the files the run reads (``inputs``; None or missing ones ignored)
    may be one of them."""

    def __init__(self, *, inputs: Iterable = ()) -> None:
        self._inputs = [_real(Path(p)) for p in inputs
                        if p is not None and str(p) != "" and Path(p).exists()]
        self._targets: dict[Path, _Target] = {}

    @staticmethod
    def _check_name(path, flag: str) -> tuple[Path, str, Path]:
        """(the path as given, as shown in messages, resolved), refused when empty,
        holding a NUL or overlong."""
        if path is None or str(path).strip() == "":
            raise OutputError(f"{flag} is empty: give a file name")
        text = os.fspath(path)
        if "\x00" in text:
            raise OutputError(f"{flag} {text!r}: a file name cannot hold a NUL character")
        if len(text.encode(errors="surrogateescape")) > PATH_MAX:
            raise OutputError(f"{flag}: the path is longer than {PATH_MAX} bytes")
        for part in Path(text).parts:
            if len(part.encode(errors="surrogateescape")) > NAME_MAX:
                raise OutputError(f"{flag} {_short(text)}: the name {_short(part)} is longer "
                                  f"than {NAME_MAX} bytes")
        return Path(text), _short(text), _real(Path(text))

    def _check_not_input(self, real: Path, flag: str, shown: str) -> None:
        for inp in self._inputs:
            if real == inp or (real.exists() and _same(real, inp)):
                raise OutputError(f"{flag} {shown} is also an input of this run; writing it "
                                  "would destroy it: give another name")
        if real in self._targets:
            other = self._targets[real]
            raise OutputError(f"{flag} {shown} is the same file as {other.flag} "
                              f"{other.shown}: give two different names")

    @staticmethod
    def _check_parent(real: Path, flag: str, shown: str) -> None:
        anc = _existing_ancestor(real)
        if not anc.is_dir():
            raise OutputError(f"{flag} {shown}: {anc} is a file, not a folder")
        if not os.access(anc, os.W_OK | os.X_OK):
            raise OutputError(f"{flag} {shown}: the folder {anc} is not writable "
                              "(permission denied)")

    def file(self, path, *, flag: str, suffixes: Sequence[str] | None = None,
             sidecar: str | None = None) -> Path:
        """Declare an output file; returns its path as given. ``suffixes``: the
        accepted endings (any case); ``sidecar``: a suffix such as ``".json"``
        naming a second file written beside it."""
        p, shown, real = self._check_name(path, flag)
        if suffixes is not None and p.suffix.lower() not in [s.lower() for s in suffixes]:
            raise OutputError(f"{flag} {shown} must end in {', '.join(suffixes)}")
        kind = self._check_existing(real, flag, shown)
        self._check_not_input(real, flag, shown)
        if kind == "file":
            self._check_parent(real, flag, shown)
        self._targets[real] = _Target(kind, flag, shown, real)
        if sidecar is not None:
            self.file(sidecar_path(p, sidecar), flag=f"{flag} (sidecar)")
        return p

    def _check_existing(self, real: Path, flag: str, shown: str) -> str:
        try:
            st = os.stat(real)
        except (FileNotFoundError, NotADirectoryError):
            return "file"  # the parent check names what is wrong
        except OSError as exc:
            raise OutputError(f"{flag} {shown}: cannot be examined ({exc.strerror})") from None
        mode = st.st_mode
        if stat.S_ISDIR(mode):
            raise OutputError(f"{flag} {shown} is a folder; give a file name")
        what = next((w for test, w in ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"),
                                       (stat.S_ISBLK, "a block device")) if test(mode)), None)
        if what is not None:
            raise OutputError(f"{flag} {shown} is {what}; an output must be a regular file "
                              "or a character device such as /dev/null")
        if stat.S_ISCHR(mode):
            return "device"
        if not mode & 0o222:
            raise OutputError(f"{flag} {shown} is read-only; make it writable or give "
                              "another name")
        return "file"

    def folder(self, path, *, flag: str) -> Path:
        """Declare an output folder, whose files are named when written."""
        p, shown, real = self._check_name(path, flag)
        if real.exists() and not real.is_dir():
            raise OutputError(f"{flag} {shown} is a file; give a folder name")
        if not real.exists():
            self._check_parent(real, flag, shown)
        elif not os.access(real, os.W_OK | os.X_OK):
            raise OutputError(f"{flag} {shown}: the folder is not writable (permission denied)")
        self._check_not_input(real, flag, shown)
        self._targets[real] = _Target("folder", flag, shown, real)
        return p

    def require_space(self, nbytes: float, *, path, flag: str) -> None:
        """Refuse a stream of ``nbytes`` that would not fit on the disk of ``path``."""
        anc = _existing_ancestor(_real(Path(path)))
        free = shutil.disk_usage(anc).free
        if nbytes + _SPACE_MARGIN > free:
            raise OutputError(f"{flag} {_short(os.fspath(path))}: the output would take about "
                              f"{_bytes(nbytes)} and {anc} has {_bytes(free)} free")

    # -- writing --------------------------------------------------------------
    @contextlib.contextmanager
    def transaction(self) -> Iterator["Transaction"]:
        """Stage every output; move them into place only if the block succeeds."""
        tx = Transaction(self)
        try:
            yield tx
            tx._commit()
        except BaseException:
            tx._discard()
            raise

    def _target_of(self, path) -> tuple[_Target, Path | None]:
        """The declared target holding ``path`` and the path inside a folder."""
        real = _real(Path(path))
        if real in self._targets:
            return self._targets[real], None
        for parent in real.parents:
            t = self._targets.get(parent)
            if t is not None and t.kind == "folder":
                return t, real.relative_to(parent)
        raise RuntimeError(f"output {path} was not declared before the run")


class Transaction:
    """The staged files of one :meth:`Outputs.transaction`."""

    def __init__(self, outputs: Outputs) -> None:
        self._outputs = outputs
        self._files: dict[Path, tuple[Path, int]] = {}  # staged -> (final, its mode)
        self._folders: dict[Path, Path] = {}  # final folder -> staging folder

    def path(self, target) -> Path:
        """Where to write ``target`` (a declared file, or a file in a declared folder)."""
        t, inside = self._outputs._target_of(target)
        if t.kind == "device":
            return t.path
        if inside is None:
            staged = next((s for s, (f, _) in self._files.items() if f == t.path), None)
            return staged or self._stage_file(t.path, t)
        final = t.path / inside
        self._check_inside(final, t)
        stage_dir = self._folders.get(t.path)
        if stage_dir is None:
            with _refusal(f"{t.flag} {t.shown}"):
                stage_dir = Path(tempfile.mkdtemp(prefix=f".{t.path.name}.", suffix=".part",
                                                  dir=_existing_ancestor(t.path / "x")))
            self._folders[t.path] = stage_dir
        staged = stage_dir / inside
        staged.parent.mkdir(parents=True, exist_ok=True)
        return staged

    def _check_inside(self, final: Path, t: _Target) -> None:
        shown = f"{t.shown.rstrip('/')}/{final.relative_to(t.path)}"
        if final.exists():
            self._outputs._check_existing(final, t.flag, shown)
        if final in self._outputs._inputs:
            raise OutputError(f"{t.flag} {shown} is also an input of this run")

    def _stage_file(self, final: Path, t: _Target) -> Path:
        with _refusal(f"{t.flag} {t.shown}"):
            fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=f".part{final.suffix}",
                                       dir=_existing_ancestor(final))
        os.close(fd)
        self._files[Path(tmp)] = final, _mode_of(final)
        return Path(tmp)

    # convenience writers -------------------------------------------------------
    def write_text(self, target, text: str) -> Path:
        """Write ``text`` (UTF-8) to ``target``."""
        p = self.path(target)
        with _refusal(os.fspath(target), _KEPT), open(p, "w", encoding="utf-8",
                                                       newline="\n") as fh:
            fh.write(text)
        return Path(target)

    def write_json(self, target, obj) -> Path:
        """Strict JSON with ``version`` (:func:`piezocantilever.io.jsonio.document`)."""
        body = document(obj) if isinstance(obj, dict) else obj
        return self.write_text(target, dumps(body, indent=2) + "\n")

    def write_csv(self, target, columns: Mapping, units: Mapping | None = None) -> Path:
        """A pandas-readable CSV (:func:`piezocantilever.io.tables.write_csv`)."""
        path = self.path(target)
        with _refusal(os.fspath(target), _KEPT):
            write_csv_file(path, columns, units)
        return Path(target)

    # commit / discard ------------------------------------------------------------
    def _commit(self) -> None:
        for staged, (final, mode) in self._files.items():
            t = self._outputs._target_of(final)[0]
            with _refusal(f"{t.flag} {t.shown}"):
                _move(staged, final, mode)
        for final_dir, stage_dir in self._folders.items():
            t = self._outputs._targets[final_dir]
            with _refusal(f"{t.flag} {t.shown}"):
                final_dir.mkdir(parents=True, exist_ok=True)
                for src in sorted(stage_dir.rglob("*")):
                    if not src.is_dir():
                        dst = final_dir / src.relative_to(stage_dir)
                        _move(src, dst, _mode_of(dst))
        self._discard()

    def _discard(self) -> None:
        """Remove what is staged (after a commit, the emptied staging folders)."""
        for staged in self._files:
            with contextlib.suppress(OSError):
                os.unlink(staged)
        for stage_dir in self._folders.values():
            shutil.rmtree(stage_dir, ignore_errors=True)
        self._files.clear()
        self._folders.clear()


_KEPT = "; nothing of this run was kept"


@contextlib.contextmanager
def _refusal(what: str, tail: str = ""):
    """An operating-system refusal to stage, write or move an output (a full disk),
    as an OutputError naming it."""
    try:
        yield
    except OSError as exc:
        raise OutputError(f"{what}: cannot be written ({exc.strerror or exc}){tail}") from None


def _mode_of(final: Path) -> int:
    """The permissions an output gets: the file's own, or a new file's under the umask."""
    if final.exists():
        return stat.S_IMODE(os.stat(final).st_mode)
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _move(src: Path, dst: Path, mode: int) -> None:
    os.chmod(src, mode)
    dst.parent.mkdir(parents=True, exist_ok=True)
    os.replace(src, dst)


@contextlib.contextmanager
def atomic_write(path, mode: str = "w", *, flag: str = "output"):
    """Open ``path`` for writing under the output policy; it appears only on success
    (for library callers writing one file; commands declare theirs with :class:`Outputs`)."""
    outs = Outputs()
    target = outs.file(path, flag=flag)
    with outs.transaction() as tx, open(tx.path(target), mode) as fh:
        yield fh


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _short(text: str, limit: int = 80) -> str:
    return text if len(text) <= limit else text[:limit] + "..."


def _bytes(n: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"
