"""A Dask cluster for the work that can leave this machine (a sweep's
designs, a batch of simulations, the files of a characterization batch):
one place that imports the optional
``dask`` extra, connects to a scheduler and closes what it opened."""

from __future__ import annotations

import os
from contextlib import contextmanager

from .errors import MissingDependencyError, ParameterError

__all__ = ["dask_client", "usable_cores", "CONNECT_TIMEOUT"]

CONNECT_TIMEOUT = "10s"  # to reach a Dask scheduler


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the system
    has one, else the machine's count): how many workers this machine gives."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


@contextmanager
def dask_client(scheduler, *, what: str):
    """``(distributed, client)`` for ``scheduler``, a scheduler address
    (``"tcp://host:8786"``) or a ``distributed.Client``; a client opened here
    is closed on leaving. ``what`` names the work in the refusal when the
    ``dask`` extra is missing."""
    try:
        import distributed
    except ImportError:  # pragma: no cover - depends on the environment
        raise MissingDependencyError(f"{what} on a Dask cluster needs the optional 'dask' "
                                     "extra: pip install 'piezocantilever[dask]'") from None
    if isinstance(scheduler, distributed.Client):
        yield distributed, scheduler
        return
    if not isinstance(scheduler, str) or not scheduler:
        raise ParameterError(f"scheduler = {scheduler!r} must be an address such as "
                             "'tcp://127.0.0.1:8786' or a distributed.Client")
    try:
        client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT)
    except OSError as exc:
        raise ParameterError(f"cannot reach the Dask scheduler at {scheduler!r}: "
                             f"{exc}") from None
    try:
        yield distributed, client
    finally:
        client.close()
