"""The C template files of the export (package data, docs/theory.md section 14):
the port's fixed code and the host tools, with ``string.Template`` fields
(``$name``, ``${P}``); C's braces stay as they are."""

from __future__ import annotations

import string
from functools import lru_cache
from importlib import resources

__all__ = ["render", "text"]


@lru_cache(maxsize=None)
def text(name: str) -> str:
    """The template file ``name`` (e.g. ``"check.c"``) as shipped with the package."""
    return resources.files(__name__).joinpath(name).read_text(encoding="utf-8")


def render(template: str, /, **fields) -> str:
    """The file ``template`` with every field substituted (KeyError on a missing one)."""
    return string.Template(text(template)).substitute(**fields)
