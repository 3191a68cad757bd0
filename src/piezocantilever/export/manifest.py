"""The manifest of an export folder: what :func:`~piezocantilever.export.export`
writes beside the port, and what the verifier accepts from it; and the name
of an export (:func:`check_name`), the C identifier that prefixes the
generated symbols and names the files, checked once, for ``--name`` and for
every manifest the verifier reads.

A folder handed to ``export --verify`` is untrusted input (docs/theory.md
section 14.7): :func:`load_manifest` accepts a manifest only when every
field the verifier uses has the form the writer gives it, the columns
rebuilt from its kind rather than read. The tolerances come from the code
(:data:`DOUBLE_TOLERANCE`, :data:`SINGLE_TOLERANCE`), never from the folder.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from ..errors import ExportError
from .precision import SINGLE_TOLERANCE

__all__ = ["FORMAT", "FORMAT_VERSION", "MANIFEST", "VECTORS", "DOUBLE_TOLERANCE",
           "SINGLE_TOLERANCE", "MAX_STATES", "tolerance_for", "step_columns", "load_manifest",
           "validate_manifest", "check_name", "C_KEYWORDS", "MAX_NAME"]

FORMAT = "piezocantilever-export"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
VECTORS = "test_vectors.csv"
DOUBLE_TOLERANCE = 1e-12  # agreement of the double port, relative to full scale
MAX_STATES = 4096  # states of an exported filter (a DPM of many modes stays far below)
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
C_KEYWORDS = frozenset("""
auto break case char const continue default do double else enum extern float for goto if
inline int long register restrict return short signed sizeof static struct switch typedef
union unsigned void volatile while _Bool _Complex _Imaginary _Alignas _Alignof _Atomic
_Generic _Noreturn _Static_assert _Thread_local alignas alignof bool constexpr false nullptr
static_assert thread_local true typeof typeof_unqual _BitInt _Decimal32 _Decimal64
_Decimal128
""".split())
# names whose NAME.h would shadow a standard header, or whose NAME.c would be check.c
_HEADER_STEMS = frozenset("""
assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal
stdalign stdarg stdatomic stdbool stddef stdint stdio stdlib stdnoreturn string tgmath
threads time uchar wchar wctype check
""".split())
MAX_NAME = 24  # NAME_reset etc. stay within the 31 significant characters of C99 5.2.4.1


def check_name(name) -> str:
    """``name`` if it can prefix the generated C identifiers and name the files.

    Refused (:class:`ExportError`): not a C identifier, a C keyword, an
    identifier C reserves (a leading underscore; ``is``/``to``/``str``/
    ``mem``/``wcs`` + lower-case letter; ``E`` + digit or capital, C99 7.26),
    the stem of a standard header or ``check`` (its files would shadow them),
    longer than 24 characters.
    """
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise ExportError(f"--name {name!r} is not a C identifier (letters, digits and _, "
                          "not starting with a digit)")
    if name in C_KEYWORDS:
        raise ExportError(f"--name {name!r} is a C keyword")
    if name.startswith("_") or re.match(r"^(is|to|str|mem|wcs)[a-z]", name) \
            or re.match(r"^E[0-9A-Z]", name):
        raise ExportError(f"--name {name!r} is an identifier C reserves for the "
                          "implementation or the standard library")
    if name.lower() in _HEADER_STEMS:
        raise ExportError(f"--name {name!r} would make {name}.h or {name}.c shadow a standard "
                          "header or the check.c tool")
    if len(name) > MAX_NAME:
        raise ExportError(f"--name {name!r} has {len(name)} characters; at most {MAX_NAME} "
                          "keep the generated identifiers within C99's 31 significant "
                          "characters")
    return name


def tolerance_for(precision: str) -> float:
    """The documented agreement of a port of ``precision`` (theory 14.7)."""
    return DOUBLE_TOLERANCE if precision == "double" else SINGLE_TOLERANCE


_VOLTAGE = ("voltage_v", "bridge voltage V_o [V], NaN when missing")
_FORCE = ("force_estimate_n", "tip force estimate [N]")


def step_columns(kind: str, base_input: str) -> tuple[list[tuple[str, str]],
                                                      list[tuple[str, str]]]:
    """(inputs, outputs) of a step: (CSV column, meaning), in argument order."""
    if kind == "controller":
        return ([_VOLTAGE,
                 ("stage_position_m", "measured stage advance a [m], NaN when missing"),
                 ("desired_force_n", "desired force f_d [N]; NaN: the command is held "
                  "(safe state)"),
                 ("desired_force_rate_n_per_s", "f_d' [N/s] (feed-forward; 0 when unknown)"),
                 ("desired_force_accel_n_per_s2", "f_d'' [N/s^2] (feed-forward; 0 when "
                  "unknown)")],
                [_FORCE, ("stage_command_v", "amplifier command u [V], held until the next "
                          "step")])
    base = ("base_position_m", "base position S [m], NaN when missing") \
        if base_input == "position" else \
        ("base_acceleration_m_per_s2", "base acceleration S'' [m/s^2], NaN when missing")
    return [_VOLTAGE, base], [_FORCE]


def _field(man: dict, key: str, allowed, where: str):
    v = man.get(key)
    if isinstance(v, bool) or v not in allowed:
        raise ExportError(f"{where}: {key} = {v!r} must be one of {list(allowed)}")
    return v


def _count(v, lo: int, hi: int, what: str, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ExportError(f"{where}: {what} = {v!r} must be an integer in [{lo}, {hi}]")
    return v


def _state(man: dict, where: str) -> None:
    layout = man.get("state")
    if not isinstance(layout, list) or not layout:
        raise ExportError(f"{where}: state = {layout!r} must be a non-empty list of "
                          "[member, type, count]")
    seen = set()
    for entry in layout:
        if not (isinstance(entry, list) and len(entry) == 3):
            raise ExportError(f"{where}: state entry {entry!r} must be [member, type, count]")
        name, typ, count = entry
        if not isinstance(name, str) or not _IDENT.fullmatch(name) or name in seen:
            raise ExportError(f"{where}: state member {name!r} must be a new C identifier")
        if typ not in ("real", "int32"):
            raise ExportError(f"{where}: state member {name} has type {typ!r}; expected "
                              "'real' or 'int32'")
        _count(count, 1, MAX_STATES, f"the count of state member {name}", where)
        seen.add(name)


def _files(man: dict, where: str) -> None:
    files = man.get("files", [])
    if not isinstance(files, list):
        raise ExportError(f"{where}: files = {files!r} must be a list of file names")
    for f in files:
        if not isinstance(f, str) or not f or Path(f).name != f or f == ".." or "\\" in f:
            raise ExportError(f"{where}: file {f!r} is not a plain file name of the folder")


def validate_manifest(man, *, where: str = MANIFEST) -> dict:
    """``man`` if it is an export manifest this version can verify (module
    docstring), with its columns replaced by those its kind implies.

    Raises
    ------
    ExportError
        One line naming the field and the rule.
    """
    if not isinstance(man, dict):
        raise ExportError(f"{where} is not an export manifest: a JSON object was expected, "
                          f"found a {type(man).__name__}")
    if man.get("format") != FORMAT:
        raise ExportError(f"{where} is not an export manifest: format = "
                          f"{man.get('format')!r}, expected {FORMAT!r}")
    if man.get("format_version") != FORMAT_VERSION:
        raise ExportError(f"{where}: format_version = {man.get('format_version')!r}; this "
                          f"version reads {FORMAT_VERSION}")
    kind = _field(man, "kind", ("estimator", "controller"), where)
    _field(man, "precision", ("double", "single"), where)
    base = _field(man, "base_input", ("position",) if kind == "controller"
                  else ("position", "acceleration"), where)
    try:
        check_name(man.get("name"))
    except ExportError as exc:
        raise ExportError(f"{where}: name: {exc}") from None
    _count(man.get("n_states"), 1, MAX_STATES, "n_states", where)
    for key, pairs in zip(("inputs", "outputs"), step_columns(kind, base)):
        cols = [c for c, _ in pairs]
        if man.get(key) != cols:
            raise ExportError(f"{where}: {key} = {man.get(key)!r}; a {kind} step has "
                              f"{cols}")
    _state(man, where)
    _files(man, where)
    targets = man.get("targets")
    if not isinstance(targets, list) or not all(isinstance(t, str) for t in targets):
        raise ExportError(f"{where}: targets = {targets!r} must be a list of names")
    return man


def load_manifest(directory) -> dict:
    """The validated ``manifest.json`` of an export folder (:func:`validate_manifest`).

    Raises
    ------
    ExportError
        The folder is not a folder, holds no manifest, or a manifest this
        version cannot verify (one line).
    """
    d = Path(directory)
    if not d.is_dir():
        raise ExportError(f"--verify {str(d)!r} is not a folder")
    p = d / MANIFEST
    if not p.is_file():
        raise ExportError(f"--verify {str(d)!r} holds no {MANIFEST}: it is not an export "
                          "folder")
    try:
        man = json.loads(p.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ExportError(f"{p}: not a readable JSON manifest ({exc})") from None
    return validate_manifest(man, where=str(p))


def inside(directory: Path, name: str) -> Path:
    """``directory / name`` if it is a regular file of ``directory`` itself
    (not a link out of it), else ExportError."""
    p = directory / name
    real = p.resolve()
    if real.parent != directory.resolve() or not real.is_file():
        raise ExportError(f"{str(p)!r} is not a file of the folder {str(directory)!r}")
    return p

