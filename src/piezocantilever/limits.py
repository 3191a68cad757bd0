"""Resource limits, checked from the request before anything is allocated.

A run whose arrays would not fit in memory, whose stream would not fit on
the disk, or whose model asks for more modes than the numerics support is
refused with a :class:`~piezocantilever.errors.ResourceError` that names the
flag, the estimate and the limit. The memory limit is half the machine's
memory, at most :data:`DEFAULT_MEMORY`; the environment variable
``PIEZOCANTILEVER_MAX_MEMORY`` (bytes, or a size such as ``32GB``) overrides
it for a user who knows better.
"""

from __future__ import annotations

import os
import re

from .errors import ResourceError

__all__ = ["memory_limit", "check_memory", "check_count", "DEFAULT_MEMORY", "MAX_MODES",
           "human_bytes"]

DEFAULT_MEMORY = 8 * 2 ** 30  # bytes
MAX_MODES = 200  # modes of a DPM-n: see check_count and docs/theory.md section 10

# a size: bytes, or a decimal (kB, MB, GB, TB) or binary (KiB, ...) multiple
_SIZE = re.compile(r"^\s*([0-9.]+)\s*(?:([kKMGT])(iB|B)?|B)?\s*$")


def memory_limit() -> int:
    """Bytes a single run may allocate (module docstring)."""
    env = os.environ.get("PIEZOCANTILEVER_MAX_MEMORY")
    if env:
        m = _SIZE.match(env)
        if not m:
            raise ResourceError(f"PIEZOCANTILEVER_MAX_MEMORY = {env!r} is not a size such as "
                                "'16GB' or a number of bytes")
        power = "KMGT".find(m.group(2).upper()) + 1 if m.group(2) else 0
        return int(float(m.group(1)) * (2 ** 10 if m.group(3) == "iB" else 1e3) ** power)
    try:
        phys = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        phys = None
    return int(min(DEFAULT_MEMORY, phys // 2)) if phys else DEFAULT_MEMORY


def human_bytes(n: float) -> str:
    for unit, scale in (("PiB", 2 ** 50), ("TiB", 2 ** 40), ("GiB", 2 ** 30), ("MiB", 2 ** 20),
                        ("KiB", 2 ** 10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def check_memory(nbytes: float, *, what: str, flag: str, hint: str = "") -> None:
    """Refuse a run that would allocate more than :func:`memory_limit` bytes.

    ``what`` says what the memory is for ("the loop's 14 recorded signals"),
    ``flag`` which option to change, ``hint`` what else to do.
    """
    limit = memory_limit()
    if nbytes > limit:
        raise ResourceError(
            f"{flag}: {what} would need about {human_bytes(nbytes)} of memory, more than the "
            f"limit of {human_bytes(limit)}" + (f"; {hint}" if hint else "")
            + " (PIEZOCANTILEVER_MAX_MEMORY raises the limit)")


def check_count(value: int, limit: int, *, flag: str, why: str) -> int:
    """Refuse a count (modes, grid points, curves) beyond ``limit``, saying why."""
    if value > limit:
        raise ResourceError(f"{flag} = {value} is more than {limit}: {why}")
    return value
