"""AFM force-curve files, read by the optional ``afmformats`` package
(docs/theory.md sections 13.7, 13.13 and 18).

afmformats gives each curve's force, measured height, segment and
metadata (spring constant, grid position). Around it this module turns
every error of a damaged file into one
:class:`~piezocantilever.errors.InputError` naming the file, and loads a
JPK file with its properties parsed by :func:`load_properties` (the syntax
of java.util.Properties) and its segments' properties resolved as
afmformats resolves them, faster and with the same values (a test compares
them): docs/theory.md section 13.13.
"""

from __future__ import annotations

import bisect
import contextlib
import functools
import itertools
import math
import re
import threading
import types
from pathlib import Path

import numpy as np

from ..errors import InputError, MissingDependencyError

__all__ = ["read_afm", "load_properties", "segment_labels", "JPK_SUFFIXES"]

JPK_SUFFIXES = (".jpk-force", ".jpk-force-map", ".jpk-qi-data", ".jpk-qi-series")
_SIMPLE = re.compile(r"^[ \t\f]*([^#!\s=:\\][^\s=:\\]*)[ \t\f]*[=:]?[ \t\f]*(.*)$")
_CONTINUED = re.compile(r"\\$", re.M)  # a line ending in a backslash (maybe continued)
_OTHER_BREAKS = re.compile("[\r\x0b\x0c\x1c\x1d\x1e\x85]")  # line ends of str.splitlines
_ESCAPES = {"t": "\t", "n": "\n", "r": "\r", "f": "\f"}
_ESCAPE = re.compile(r"\\(u[0-9a-fA-F]{4}|.)", re.S)
# the first letters of a word that float() refuses (it takes inf, infinity, nan)
_WORD_START = frozenset("abcdefghjklmopqrstuvwxyzABCDEFGHJKLMOPQRSTUVWXYZ")
_lock = threading.Lock()
_active = [0]


def load_properties(fh, mapping=dict):
    """The key -> value pairs of a Java ``.properties`` file (the syntax of
    java.util.Properties, docs/theory.md section 13.13); ``fh`` is a binary
    or text file object."""
    data = fh.read()
    text = data.decode("latin-1") if isinstance(data, bytes) else data
    if not _OTHER_BREAKS.search(text) and not _CONTINUED.search(text):
        plain = _plain_pairs(text)
        if plain is not None:
            return mapping(plain)
    out = {}
    lines = iter(text.splitlines())
    for line in lines:
        while _continues(line):  # an odd number of trailing backslashes
            line = line[:-1] + next(lines, "").lstrip(" \t\f")
        stripped = line.lstrip(" \t\f")
        if not stripped or stripped[0] in "#!":
            continue
        m = None if "\\" in stripped else _SIMPLE.match(stripped)
        k, v = (m.group(1), m.group(2)) if m is not None else _escaped_pair(stripped)
        out[k] = v
    return mapping(out)


def _plain_pairs(text: str) -> list | None:
    """The (key, value) pairs of a text whose lines are each blank, a
    comment, a line holding a backslash escape (read on its own) or
    ``key=value`` (or a lone key) with no space, tab, form feed or colon in
    the key and none of the first three opening the value; None for another
    text. ``text`` has no continued line and no line end but \\n."""
    pairs, keys, values = [], [], []
    for line in text.split("\n"):
        if not line or line[0] in "#!":
            continue
        if "\\" in line:
            line = line.lstrip(" \t\f")
            if line and line[0] not in "#!":
                pairs.append(_escaped_pair(line))
            continue
        k, _, v = line.partition("=")
        pairs.append((k, v))
        keys.append(k)
        values.append(v)
    keys, values = "\n".join(keys), "\n" + "\n".join(values)
    if any(c in keys for c in " \t\f:") or any("\n" + c in values for c in " \t\f"):
        return None
    return pairs


def _continues(line: str) -> bool:
    n = len(line) - len(line.rstrip("\\"))
    return n % 2 == 1


def _escaped_pair(line: str) -> tuple[str, str]:
    """(key, value) of a logical line holding backslash escapes."""
    i = 0
    while i < len(line) and line[i] not in "=: \t\f":
        i += 2 if line[i] == "\\" else 1
    rest = line[i:].lstrip(" \t\f")
    if rest[:1] in ("=", ":"):
        rest = rest[1:].lstrip(" \t\f")
    return _unescape(line[:i]), _unescape(rest)


def _unescape(text: str) -> str:
    return _ESCAPE.sub(lambda m: chr(int(m[1][1:], 16)) if len(m[1]) == 5
                       else _ESCAPES.get(m[1], m[1]), text)


@contextlib.contextmanager
def _fast_properties():
    """afmformats' JPK reader parses with :func:`load_properties` and puts
    the shared properties in with :func:`_segment_properties` meanwhile."""
    from afmformats.formats.fmt_jpk import jpk_reader
    with _lock:
        reader = jpk_reader.JPKReader
        if _active[0] == 0:
            _active.append((jpk_reader.jprops, reader._get_index_segment_properties,
                            reader.get_metadata))
            # the one function of jprops that afmformats' JPK reader calls
            jpk_reader.jprops = types.SimpleNamespace(load_properties=load_properties)
            reader._get_index_segment_properties = _cached_properties()
            reader.get_metadata = _cached_metadata(reader.get_metadata)
        _active[0] += 1
    try:
        yield
    finally:
        with _lock:
            _active[0] -= 1
            if _active[0] == 0:
                (jpk_reader.jprops, reader._get_index_segment_properties,
                 reader.get_metadata) = _active.pop()


def _cached_properties():
    """:func:`_segment_properties` kept per (reader, index, segment), however
    the segment is passed (afmformats passes it by position and by name)."""
    cached = functools.lru_cache()(_segment_properties)
    return lambda reader, index, segment=None: cached(reader, index, segment)


def _cached_metadata(get_metadata):
    """afmformats' ``get_metadata`` of one segment kept per (reader, index,
    segment): its data reader asks for it again for every column (and for
    the earlier segments' durations); nothing it returns is changed in
    place (a curve's merged metadata is built from deep copies)."""
    cached = functools.lru_cache()(get_metadata)
    return lambda reader, index, segment=None: (get_metadata(reader, index) if segment is None
                                                else cached(reader, index, segment))


def _segment_properties(reader, index, segment):
    """The properties of one curve's segment, as afmformats' own
    ``JPKReader._get_index_segment_properties`` gives them (a test compares
    them), by the rules of docs/theory.md section 13.13: the headers, the
    shared properties in place of their references, numbers as floats and
    the user's spring constant and sensitivity."""
    from afmformats.formats.fmt_jpk import jpk_meta, jpk_reader
    prop = dict(_index_header(reader, index))
    if segment is not None:
        path = reader.get_index_segment_path(index, segment) + "segment-header.properties"
        with jpk_reader.ArchiveCache.get(reader.path).open(path, "r") as fd:
            prop.update(load_properties(fd))
    by_prefix = _shared_by_prefix(reader)
    for key in sorted(prop):
        if ".*" in key:
            prop.update(by_prefix(key, prop[key]))
    prop.update(reader._properties_general)
    prop = {p: _NUMBERS[v] if isinstance(v, str) else _number(v) for p, v in prop.items()}
    for p in [p for p, v in prop.items() if v != v]:
        del prop[p]  # NaN
    recipe = jpk_meta.get_primary_meta_recipe()
    for key, slot, unit in (("spring constant", "distance", "N"), ("sensitivity", "volts", "m")):
        for mult in recipe[key] if key in reader._user_metadata else ():
            base = mult.rsplit(".", 1)[0]
            prop[mult] = reader._user_metadata[key]
            prop[base + ".offset"] = 0
            prop[base + ".unit"] = unit
            prop[mult.rsplit(".", 2)[0] + ".base-calibration-slot"] = slot
    return prop


class _Numbers(dict):
    """text -> ``float(text)``, or the text where float() refuses it (kept
    for the texts seen, which repeat from curve to curve; emptied when it
    grows past a bound)."""

    def __missing__(self, text):
        if len(self) > 200_000:
            self.clear()
        self[text] = value = _number(text)
        return value


def _number(v):
    if isinstance(v, str) and v[:1] in _WORD_START:
        return v  # a word: float() refuses it
    try:
        return float(v)
    except (TypeError, ValueError):
        return v


_NUMBERS = _Numbers()


@functools.lru_cache(maxsize=8)
def _index_header(reader, index) -> dict:
    """A curve's ``header.properties``, as text (kept for its segments)."""
    from afmformats.formats.fmt_jpk import jpk_reader
    arc = jpk_reader.ArchiveCache.get(reader.path)
    with arc.open(reader.get_index_path(index) + "header.properties", "r") as fd:
        return load_properties(fd)


@functools.lru_cache(maxsize=4)
def _shared_by_prefix(reader):
    """``lookup(key, n)``: the (``HEAD.VAR``, value) pairs that reference
    ``key`` = ``HEAD.MEDIATOR.*`` with value ``n`` stands for: the shared
    properties ``MEDIATOR.n.VAR``, in the order of their sorted keys, found
    by bisection in the sorted keys; each answer kept (a force map asks the
    same for every curve)."""
    shared = reader._properties_shared
    keys = sorted(shared)
    known = {}

    def lookup(key, n):
        if (key, n) not in known:
            head, mediator = key.rsplit(".", 2)[0], ".".join(key.split(".")[-2:-1])
            start = f"{mediator}.{n}."
            found = []
            for k2 in itertools.islice(keys, bisect.bisect_left(keys, start), None):
                if not k2.startswith(start):
                    break
                found.append((f"{head}.{k2.split('.', 2)[2]}", shared[k2]))
            known[key, n] = found
        return known[key, n]
    return lookup


def _errors() -> tuple:
    """What afmformats and the libraries under it raise on a file it cannot
    read: its own errors derive from BaseException, not Exception."""
    import struct
    import zipfile
    import zlib

    import afmformats.errors as ae
    return (ae.AFMFileFormatError, ae.MissingMetaDataError, OSError, ValueError, KeyError,
            IndexError, TypeError, AttributeError, EOFError, UnicodeError, zlib.error,
            zipfile.BadZipFile, struct.error, StopIteration, NotImplementedError)


@contextlib.contextmanager
def _quiet(logger_name: str):
    """Keep a library's logged tracebacks off stderr (the error is reported
    as one line instead)."""
    import logging
    log = logging.getLogger(logger_name)
    old = log.propagate, log.disabled
    log.propagate, log.disabled = False, True
    try:
        yield
    finally:
        log.propagate, log.disabled = old


def _load(path: Path) -> list[tuple]:
    """(data, metadata, segment styles) of each curve of the file; the styles
    are None where the format does not name its segments."""
    import afmformats
    if path.suffix.lower() in JPK_SUFFIXES:
        from afmformats.formats.fmt_jpk.jpk_reader import JPKReader
        with _fast_properties():
            reader = JPKReader(path)
            return [_jpk_curve(reader, i) for i in range(len(reader))]
    return [(d, d.metadata, None) for d in afmformats.load_data(path)]


_JPK_COLUMNS = ("force", "height (measured)", "segment", "time")
# the segment styles afmformats' JPK reader knows
JPK_STYLES = ("extend", "pause", "retract")


def _jpk_curve(reader, index: int) -> tuple:
    """One curve of a JPK file through afmformats' reader, with the style
    (``extend``, ``retract``, ``pause``, ...) each segment's header gives."""
    styles = _jpk_styles(reader, index)
    odd = sorted(set(styles or ()) - set(JPK_STYLES))
    if odd:
        raise InputError(f"{Path(reader.path).name}: curve {index} has a segment of style "
                         f"'{odd[0]}'; afmformats reads JPK segments of the styles "
                         f"{', '.join(JPK_STYLES)}")
    data = {c: reader.get_data(column=c, index=index) for c in _JPK_COLUMNS}
    # the curve's metadata as afmformats merges its segments' (the first
    # segment's values last), without its copies: durations and point
    # counts, which it sums, are not used
    md = {}
    for seg in reversed(reader.get_index_segment_numbers(index)):
        md.update(reader.get_metadata(index, seg))
    return data, md, styles


def _jpk_styles(reader, index: int) -> list[str] | None:
    # afmformats merges a segment's header with the file's shared data (where
    # force maps keep the segment settings); the merged properties are what
    # it has already parsed to read the data
    styles = []
    for seg in reader.get_index_segment_numbers(index):
        prop = reader._get_index_segment_properties(index, seg)
        style = (prop.get("force-segment-header.settings.segment-settings.style")
                 or prop.get("force-segment-header.settings.style"))
        if not isinstance(style, str):
            return None
        styles.append(style.strip().lower())
    return styles


def segment_labels(seg: np.ndarray, styles: list[str] | None) -> np.ndarray:
    """approach / dwell / retract per sample from a file's segment numbers
    ``seg`` and, where the format gives them, each segment's style (the rule
    of docs/theory.md section 13.6, *Segments*; a record with no retract is
    all approach and dwell, a creep-compliance record)."""
    seg = np.asarray(seg).astype(np.intp)
    last = int(seg.max()) if seg.size else 0
    if styles is None or len(styles) != last + 1:
        end_app, first_ret = 0, max(last, 1)
    else:
        ext = [i for i, s in enumerate(styles) if s == "extend"]
        ret = [i for i, s in enumerate(styles) if s == "retract" and (not ext or i > ext[0])]
        first_ret = ret[0] if ret else last + 1
        before = [i for i in ext if i < first_ret]
        end_app = before[-1] if before else -1
    per_segment = np.array(["approach" if i <= end_app else "dwell" if i < first_ret
                            else "retract" for i in range(last + 1)], dtype=object)
    return per_segment[seg]


def read_afm(path: Path) -> list[tuple[str, dict, dict]]:
    """(source, columns, attrs) of each curve of an AFM file (the columns of
    :class:`~piezocantilever.characterization.reading.RawCurve`, SI)."""
    import importlib.util
    if importlib.util.find_spec("afmformats") is None:
        raise MissingDependencyError(f"{path.name}: reading AFM force-curve formats needs the "
                                     f"optional afmformats package (pip install "
                                     f"'piezocantilever[afm]')")
    if path.stat().st_size == 0:
        raise InputError(f"{path.name} is empty")
    try:
        with _quiet("afmformats"):
            loaded = _load(path)
            if not loaded:
                raise InputError(f"{path.name}: afmformats finds no force curve in it")
            return [_curve(path, data, md, styles, i, len(loaded))
                    for i, (data, md, styles) in enumerate(loaded)]
    except _errors() as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"{path.name}: afmformats cannot read it ({_why(exc)})") from None


def _why(exc) -> str:
    name = type(exc).__name__
    if name == "MissingMetaDataError":
        return (f"{name}: the file lacks {', '.join(map(str, getattr(exc, 'meta_keys', [])))}"
                " (afmformats needs it to give the force)" if getattr(exc, "meta_keys", None)
                else f"{name}: {' '.join(str(exc).split())[:200]}")
    if name in ("FileFormatNotSupportedError", "BadZipFile", "NotImplementedError"):
        return f"{name}: not a file of this format; truncated, damaged or of another kind"
    text = " ".join(str(exc).split())
    return f"{name}: " + (text[:200] + ("..." if len(text) > 200 else ""))


def _curve(path: Path, data, md, styles, i: int, n: int) -> tuple[str, dict, dict]:
    names = list(data.keys()) if hasattr(data, "keys") else list(data.columns)
    missing = [c for c in ("force", "height (measured)", "segment") if c not in names]
    if missing:
        raise InputError(f"{path.name}: curve {i} has no {', '.join(missing)} data "
                         f"(it has {', '.join(names)})")
    cols = {"force": np.asarray(data["force"], float),
            # heights decrease toward the sample: the advance is -height
            "base_position": -np.asarray(data["height (measured)"], float)}
    if "time" in names:
        cols["time"] = np.asarray(data["time"], float)
    cols["segment"] = segment_labels(data["segment"], styles)
    sizes = {name: len(v) for name, v in cols.items()}
    if len(set(sizes.values())) > 1:
        raise InputError(f"{path.name}: curve {i}'s channels differ in length ("
                         + ", ".join(f"{k} {v}" for k, v in sizes.items())
                         + " samples); the file is damaged")
    attrs = {}
    k = md.get("spring constant")
    if k is not None and math.isfinite(float(k)):
        attrs["spring_constant"] = float(k)
    if "position x" in md and "position y" in md:
        attrs["position"] = (float(md["position x"]), float(md["position y"]))
    if "grid index x" in md:
        attrs["grid_index"] = (int(md["grid index x"]), int(md["grid index y"]))
    return (path.name if n == 1 else f"{path.name}:{i}"), cols, attrs
