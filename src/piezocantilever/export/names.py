"""Names of an export: the C identifier that prefixes the generated symbols and
names the files (docs/theory.md section 14.7), checked once, for ``--name``
and for every manifest the verifier reads."""

from __future__ import annotations

import re

from ..errors import ExportError

__all__ = ["check_name", "C_KEYWORDS", "MAX_NAME"]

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
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
MAX_NAME = 24  # NAME_reset etc. stay within the 31 significant characters of C99 5.2.4.1


def check_name(name) -> str:
    """``name`` if it can prefix the generated C identifiers and name the files.

    Refused (:class:`ExportError`): not a C identifier, a C keyword, an
    identifier C reserves (a leading underscore; ``is``/``to``/``str``/
    ``mem``/``wcs`` + lower-case letter; ``E`` + digit or capital, C99 7.26),
    the stem of a standard header or ``check`` (its files would shadow them),
    longer than 24 characters.
    """
    if not isinstance(name, str) or not _IDENT.fullmatch(name):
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
