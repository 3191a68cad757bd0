"""Kernels compiled by numba on first real use and interpreted before it.

Every compiled loop of the package is a :class:`Kernel`: a plain Python
function, written in the subset numba compiles, and two ways to run it.

- **Interpreted.** A short job in a process that has not compiled the
  kernel runs the same function as Python, its callees interpreted too,
  within a budget of work per kernel and process (``budget``, in the
  kernel's own unit: samples, states x samples, controller steps, calls).
  It costs less than importing numba, let alone compiling, which is what
  makes a first short run of a fresh install as fast as later ones.
- **Compiled.** Everything beyond is compiled, once, for the one signature
  used, with ``cache=True`` (later processes load the object code from
  numba's disk cache), callees compiled as part of it.

Both give the same bits: Python floats are IEEE doubles and the compiled
code neither reassociates nor contracts (no ``fastmath``), so a record run
interpreted, compiled, in chunks or on threads gives one result (docs/theory.md
section 10.5).

A kernel calls another by its module-level name, as numba requires; the
interpreted function and the compiled one are the same code object with
those names bound to the callees' interpreted functions or numba
dispatchers (:attr:`Kernel.python`, :meth:`Kernel.jitted`). numba itself
is imported only by :meth:`Kernel.jitted`.

:func:`compiling` makes every kernel compile regardless of its budget (what
a warm-up runs in), and :class:`Background` compiles kernels in child
processes while this one goes on.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import threading
import types
from pathlib import Path

__all__ = ["OPTIONS", "Kernel", "kernel", "compiling", "Background"]

OPTIONS = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")


class Kernel:
    """A function run interpreted while its job is small, else compiled (module docstring).

    Parameters
    ----------
    func : callable
        The loop, in numba's subset of Python.
    budget : float
        Work this kernel may interpret in one process before it compiles
        (0: compiled from the first call); the unit is the ``work`` its
        callers pass (one per call by default).
    inline : bool
        Inline into callers at numba's IR level (small per-sample steps).
    slp : bool
        Compile with LLVM's SLP vectoriser on (numba leaves it off): it turns
        per-lane statements into SIMD instructions.
    **options
        Further :func:`numba.njit` options (beyond :data:`OPTIONS`).
    """

    def __init__(self, func, *, budget: float = 0.0, inline: bool = False,
                 slp: bool = False, **options):
        self.py_func = func
        self.__name__ = func.__name__
        self.__qualname__ = func.__qualname__
        self.__doc__ = func.__doc__
        self.__module__ = func.__module__
        self.__wrapped__ = func
        self.budget = float(budget)
        self.slp = slp
        self.options = dict(OPTIONS, **options)
        if inline:
            self.options["inline"] = "always"
        self.dispatcher = None  # set once this kernel is compiled from a direct call
        self.interpreted = 0.0  # work interpreted so far in this process
        self._python = None
        self._jitted = None
        self._lock = threading.RLock()

    def _rebound(self, replace) -> types.FunctionType:
        """``py_func`` with every module-level :class:`Kernel` it names
        replaced by ``replace(kernel)``."""
        f = self.py_func
        g = dict(f.__globals__)
        for name in f.__code__.co_names:
            v = g.get(name)
            if isinstance(v, Kernel):
                g[name] = replace(v)
        out = types.FunctionType(f.__code__, g, f.__name__, f.__defaults__, f.__closure__)
        out.__qualname__ = f.__qualname__
        out.__doc__ = f.__doc__
        out.__module__ = f.__module__
        return out

    @property
    def python(self) -> types.FunctionType:
        """The function as plain Python, calling its callees as plain Python."""
        if self._python is None:
            self._python = self._rebound(lambda k: k.python)
        return self._python

    def jitted(self):
        """The numba dispatcher (created on first need, not compiled yet)."""
        with self._lock:
            if self._jitted is None:
                import numba as nb
                self._jitted = nb.njit(**self.options)(self._rebound(lambda k: k.jitted()))
            return self._jitted

    def __call__(self, *args, work: float = 1.0):
        """Run on ``args``: interpreted while the work interpreted so far in
        this process, this call's included, stays within the budget (so that
        many short runs do not each pay the interpreter), else compiled."""
        d = self.dispatcher
        if d is not None:
            return d(*args)
        if not _FORCE and self.interpreted + work <= self.budget:
            self.interpreted += work
            return self.python(*args)
        with self._lock:  # threads of simulate_many: one compiles
            if self.dispatcher is None:
                self.compile(args)
        return self.dispatcher(*args)

    def compile(self, args) -> None:
        """Compile (or load from the disk cache) the signature of ``args``.
        A kernel with the SLP vectoriser is compiled here with it on (under
        numba's compiler lock, the setting restored after); any other on its
        first call, by numba (which also fills omitted defaults). The object
        code goes to the disk cache like any other. While a
        :class:`Background` process is compiling this kernel, it waits for
        that, then loads the result from the cache."""
        if _BACKGROUND is not None:
            _BACKGROUND.wait_for(self)
        disp = self.jitted()
        if self.slp:
            import numba as nb
            from numba.core import config
            from numba.core.compiler_lock import global_compiler_lock
            with global_compiler_lock:
                old = config.SLP_VECTORIZE
                config.SLP_VECTORIZE = 1
                try:
                    disp.compile(tuple(nb.typeof(a) for a in args))
                finally:
                    config.SLP_VECTORIZE = old
        self.dispatcher = disp


def kernel(func=None, **options):
    """Decorator form of :class:`Kernel`: ``@kernel`` or ``@kernel(budget=...)``."""
    if func is None:
        return lambda f: Kernel(f, **options)
    return Kernel(func, **options)


_FORCE = False  # compile on every call (compiling())
_BACKGROUND = None  # the Background process of this one, if any


@contextlib.contextmanager
def compiling():
    """Within this block every kernel called is compiled (or loaded from the
    disk cache), budgets or not: what :func:`piezocantilever.kernels.warm_up` runs in."""
    global _FORCE
    old, _FORCE = _FORCE, True
    try:
        yield
    finally:
        _FORCE = old


class Background:
    """Compile kernels into numba's disk cache in other processes while this
    one goes on (``with Background(parts, plan): ...``).

    The parts go, in turn, to one child process per core this process may
    use (at most one a part): numba compiles in Python under one lock, so
    only processes compile in parallel, and this process, which meanwhile
    runs what needs no kernel (drawing figures, say), shares the cores with
    them. Each
    child runs :func:`piezocantilever.kernels.warm_up` on its parts and
    names each on its output when done. A kernel of a part that is not done
    yet (``plan``: part -> kernels), when this process needs it compiled,
    waits for it and then loads the object code from the cache instead of
    compiling it a second time; a part that is done is loaded at once. With
    one core, or no parts, nothing is started. The block's exit
    waits for the children a bounded time (not at all after an error), then
    stops them.

    It is how ``reproduce`` compiles the kernels of its later studies while
    its first studies draw their figures.
    """

    WAIT_S = 300.0  # longest wait for a part a child is compiling
    EXIT_S = 60.0  # longest wait for the children at the block's exit

    def __init__(self, parts, plan: dict):
        self.parts = tuple(parts)
        self._part_of = {id(k): p for p in self.parts for k in plan.get(p, ())}
        self._done = set()
        self._cond = threading.Condition()
        self._procs = {}
        self._readers = []

    def __enter__(self):
        global _BACKGROUND
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") \
            else (os.cpu_count() or 1)  # the cores this process may use
        if not self.parts or cores < 2 or _BACKGROUND is not None:
            return self
        src = str(Path(__file__).resolve().parents[2])  # the folder holding the package
        env = dict(os.environ)
        env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH")
                                   else "")
        code = ("import sys; from piezocantilever.kernels import warm_up; "
                "warm_up(sys.argv[1:], report=lambda p: print(p, flush=True))")
        n = min(len(self.parts), cores)
        for i in range(n):
            parts = self.parts[i::n]
            proc = subprocess.Popen([sys.executable, "-c", code, *parts],
                                    stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                    stdin=subprocess.DEVNULL, env=env, text=True)
            self._procs.update((p, proc) for p in parts)
            reader = threading.Thread(target=self._read, args=(parts, proc), daemon=True)
            reader.start()
            self._readers.append(reader)
        _BACKGROUND = self
        return self

    def _read(self, parts, proc) -> None:
        for line in proc.stdout:
            with self._cond:
                self._done.add(line.strip())
                self._cond.notify_all()
        with self._cond:  # ended: the wait for any of its parts is over
            self._done.update(parts)
            self._cond.notify_all()

    def wait_for(self, k: Kernel) -> None:
        """Return once ``k``'s part is done or its child has ended, or after
        :attr:`WAIT_S` (at once for a kernel no child compiles)."""
        part = self._part_of.get(id(k))
        if part is None or part not in self._procs:
            return
        with self._cond:
            self._cond.wait_for(lambda: part in self._done, self.WAIT_S)

    def __exit__(self, *exc):
        global _BACKGROUND
        if not self._procs:
            return False
        _BACKGROUND = None
        procs = list(dict.fromkeys(self._procs.values()))
        for proc in procs:
            try:  # an error or an interrupt in the block stops them at once
                proc.wait(timeout=self.EXIT_S if exc[0] is None else 0.0)
            except subprocess.TimeoutExpired:
                proc.terminate()
                proc.wait()
        for reader in self._readers:
            reader.join(timeout=5.0)
        for proc in procs:
            proc.stdout.close()
        return False
