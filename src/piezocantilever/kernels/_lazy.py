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
import signal
import subprocess
import sys
import threading
import types
from pathlib import Path

__all__ = ["OPTIONS", "Kernel", "kernel", "compiling", "Background", "serve"]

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
    one goes on (``with Background(parts, plan, serve=...): ...``).

    One child process is started (``serve`` names the function it runs, see
    :func:`serve`), with as many workers as this process may use cores: it
    imports what compiling needs in stages, forking a sibling for the parts
    of each stage as soon as its imports are done (where the system forks;
    else it works alone), so that nothing is imported twice. The workers
    take the parts in the order given, each the next one left when it is
    free, so that the parts needed first are done first; numba compiles in
    Python under one lock, so only processes compile in parallel. This
    process, which meanwhile runs what needs no kernel (drawing figures,
    say), shares the cores with them. A worker names each part on the
    child's output when done. A kernel of a part that
    is not done yet (``plan``: part -> kernels, or a function returning
    that, called on the first wait), when this process needs it
    compiled, waits for it and then loads the object code from the cache
    instead of compiling it a second time; a part that is done is loaded at
    once. With one core, or no parts, nothing is started. The block's exit
    waits for the children a bounded time (not at all after an error), then
    stops them all.

    It is how ``reproduce`` compiles the kernels of its later studies while
    its first studies draw their figures.
    """

    WAIT_S = 300.0  # longest wait for a part a child is compiling
    EXIT_S = 60.0  # longest wait for the children at the block's exit

    def __init__(self, parts, plan, *, serve: str):
        self.parts = tuple(parts)
        self.serve = serve
        self._plan = plan  # or a function giving it, called on the first wait
        self._part_of = None
        self._done = set()
        self._cond = threading.Condition()
        self._proc = None
        self._reader = None

    def __enter__(self):
        global _BACKGROUND
        from ..cluster import usable_cores
        cores = usable_cores()
        if not self.parts or cores < 2 or _BACKGROUND is not None:
            return self
        src = str(Path(__file__).resolve().parents[2])  # the folder holding the package
        env = dict(os.environ)
        env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH")
                                   else "")
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            env[var] = "1"  # the children's algebra is tiny: no threads to share the cores
        module, _, func = self.serve.rpartition(".")
        code = f"import sys; from {module} import {func}; {func}(int(sys.argv[1]), sys.argv[2:])"
        workers = min(len(self.parts), cores)
        self._proc = subprocess.Popen(
            [sys.executable, "-c", code, str(workers), *self.parts], stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL, env=env, text=True,
            start_new_session=os.name == "posix")  # its own group, stopped as one
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        _BACKGROUND = self
        return self

    def _read(self) -> None:
        try:
            for line in self._proc.stdout:
                with self._cond:
                    self._done.add(line.strip())
                    self._cond.notify_all()
        except (OSError, ValueError):  # the pipe closed under it: the same as its end
            pass
        with self._cond:  # all ended: the wait for any part is over
            self._done.update(self.parts)
            self._cond.notify_all()

    @property
    def started(self) -> bool:
        """Whether children were started."""
        return self._proc is not None

    def wait_for(self, k: Kernel) -> None:
        """Return once ``k``'s part is done or the children have ended, or
        after :attr:`WAIT_S` (at once for a kernel no child compiles)."""
        if self._proc is None:
            return
        if self._part_of is None:
            plan = self._plan() if callable(self._plan) else self._plan
            self._part_of = {id(kk): p for p in self.parts for kk in plan.get(p, ())}
        part = self._part_of.get(id(k))
        if part is None:
            return
        with self._cond:
            self._cond.wait_for(lambda: part in self._done, self.WAIT_S)

    def __exit__(self, *exc):
        global _BACKGROUND
        if self._proc is None:
            return False
        _BACKGROUND = None
        proc = self._proc
        try:  # an error or an interrupt in the block stops them at once
            proc.wait(timeout=self.EXIT_S if exc[0] is None else 0.0)
        except subprocess.TimeoutExpired:
            pass
        finally:  # even when an interrupt ends the wait itself
            self._stop()
        return False

    def _stop(self) -> None:
        """Stop the first child and the siblings it forked, and the reader."""
        proc = self._proc
        # a first child that ended well has waited for its siblings; else the
        # group (siblings included) is stopped, by its id while it still exists
        if proc.poll() is None or proc.returncode != 0:
            if os.name == "posix":
                try:
                    os.killpg(proc.pid, signal.SIGTERM)
                except (ProcessLookupError, PermissionError):
                    pass
            else:
                proc.terminate()
        proc.wait()
        self._reader.join(timeout=5.0)
        if not self._reader.is_alive():  # else a sibling still holds the pipe: leave it
            proc.stdout.close()


_RECORD = 64  # bytes of one part's rank and name in a queue of parts
NICE_STEP = 5  # niceness a worker adds for each part ahead of the one it takes


def _yield_to_earlier(rank: int) -> None:
    """Lower this worker's priority to ``NICE_STEP * rank`` (never raise it):
    while the cores are short, the parts needed first get them first, and
    the process that needs them keeps its own priority (POSIX only)."""
    if not hasattr(os, "getpriority"):
        return
    want = min(19, NICE_STEP * rank)
    try:
        if want > os.getpriority(os.PRIO_PROCESS, 0):
            os.setpriority(os.PRIO_PROCESS, 0, want)
    except OSError:
        pass


def serve(workers: int, stages, *, run) -> None:
    """The children's side of :class:`Background`.

    ``stages`` is a sequence of ``(prepare, parts)``: the parts that need
    what ``prepare()`` imports (beyond the earlier stages' imports). This
    process runs the stages' ``prepare`` in turn; after each but the last it
    forks a sibling for that stage's parts, and after the last it works on
    that stage itself, with any workers of ``workers`` left forked beside
    it. So the parts of the first stage start as soon as its imports are
    done, and no process imports a thing twice. Each worker takes parts,
    one at a time, the next one left, from its stage's queue and then from
    the earlier stages' (whose imports it holds), ``run(part)`` it, and
    prints its name. A worker runs the part of rank i (its place in the
    order given, counted over all stages) at niceness :data:`NICE_STEP` x i
    or more: the parts needed first get the cores first, and the parent
    keeps its own priority. Where processes are not forked (other systems than
    Linux) this process runs everything. It returns when all its siblings
    have."""
    stages = [(prep, tuple(parts)) for prep, parts in stages if parts]
    sys.stdout.flush()  # the names go out alone on the output: whatever else
    report = os.dup(sys.stdout.fileno())  # prints goes to the null device
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, sys.stdout.fileno())
    os.close(null)
    queues = []
    rank = 0
    for _, parts in stages:
        r, w = os.pipe()
        for part in parts:  # fixed-size records: a read takes exactly one
            os.write(w, f"{rank} {part}".encode().ljust(_RECORD)[:_RECORD])
            rank += 1
        os.close(w)
        queues.append(r)
    # fork where it is safe after numpy and numba are loaded (Linux; macOS's
    # system libraries are not fork-safe, Windows has no fork)
    can_fork = hasattr(os, "fork") and sys.platform.startswith("linux")
    left = max(1, workers)
    siblings = []
    for s, (prepare, _) in enumerate(stages):
        prepare()
        last = s == len(stages) - 1
        n_fork = (left - 1) if last else (1 if left > 1 else 0)
        for _ in range(n_fork if can_fork else 0):
            siblings.append(_fork(queues[s::-1], run, report))
            left -= 1
    _take(queues[::-1], run, report)  # this process: the last stage first
    for pid in siblings:
        os.waitpid(pid, 0)


def _fork(queues, run, report: int) -> int:
    """A sibling working on ``queues`` in turn; returns its process id."""
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid:
        return pid
    code = 0  # the sibling: its loop, then gone without this process's cleanup
    try:
        _take(queues, run, report)
    except BaseException:
        code = 1
    finally:
        sys.stdout.flush()
        os._exit(code)


def _take(queues, run, report: int) -> None:
    """Run parts from each of ``queues`` in turn until all are empty, each
    named on ``report`` when done, in one write (atomic on a pipe)."""
    for r in queues:
        while True:
            rec = os.read(r, _RECORD)
            if not rec:
                break
            rank, part = rec.decode().split(maxsplit=1)
            part = part.strip()
            _yield_to_earlier(int(rank))
            run(part)
            os.write(report, f"{part}\n".encode())
