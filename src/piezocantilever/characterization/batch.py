"""Many curves: a folder of records, a glob, or files holding many curves
(docs/theory.md section 18).

Every curve is identified on its own; one that cannot be (unreadable,
refused, no contact) gets a failed row with the reason, its id and its
position, and the batch goes on. The files are shared among processes on
this machine (``workers``) or a Dask cluster (``scheduler``,
:func:`piezocantilever.cluster.dask_client`); their rows
(:mod:`.results_file`) are appended to the results file (``results``) as
each file finishes, so that a run holds only the files in flight and
resumes where it stopped (``resume``), with the same rows, bit for bit.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
from collections import Counter
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import IdentificationError, ParameterError
from ..io.jsonio import to_jsonable
from ..results import Result
from .fit import identify_curve
from .options import FitOptions
from .reading import read_curves
from .records import prepare_curve
from .result import Identification, failed
from .results_file import ResultsWriter, column_kind, read_results, row_of, row_units
from .sources import Sources, curve_id, find_sources, fingerprint, list_sources, options_hash

__all__ = ["BatchResult", "identify_many", "list_sources", "Run"]

_PARALLEL_MIN_FILES = 8
_IN_FLIGHT_PER_WORKER = 4
_RUN_KEYS = ("data", "prep")  # extra entries that re-identify a curve, not summary facts
_PREP_KEYS = ("force_estimate", "base_sign", "force_sign", "spring_constant")
MAX_JSON_CURVES = 10_000  # beyond this, summary.json carries the summary alone


@dataclass(frozen=True)
class Run:
    """What every curve of a batch is identified with (sent to each worker)."""

    sensor: object
    options: FitOptions
    prep: dict
    keep: bool = True  # return the Identification objects with the rows


@dataclass(frozen=True)
class _Job:
    path: str
    name: str
    input_hash: str


def _one_file(job: _Job, run: Run) -> list[tuple[dict, Identification | None]]:
    """Every curve of one file as (row, identification or None)."""
    try:
        raws = read_curves(job.path, units=run.prep.get("units"),
                           columns=run.prep.get("columns"))
    except (ValueError, OSError) as exc:  # the readers' errors name the file
        ident = failed(run.options, None, str(exc) if job.name in str(exc)
                       else f"{job.name}: {exc}")
        ident.info["source"] = job.name
        return [(row_of(ident, curve_id=curve_id(job.name, 0), file=job.name, index=0,
                        input_hash=job.input_hash), None)]
    out = []
    prep = {k: run.prep[k] for k in _PREP_KEYS if k in run.prep}
    for i, raw in enumerate(raws):
        cid = curve_id(job.name, i)
        try:
            ident = identify_curve(prepare_curve(raw, run.sensor, **prep), run.options)
        except ValueError as exc:
            ident = failed(run.options, None, str(exc), info={"source": raw.source})
        pos = raw.attrs.get("position")
        row = row_of(ident, curve_id=cid, file=job.name, index=i, position=pos,
                     input_hash=job.input_hash)
        if run.keep:
            info = dict(ident.info, curve_id=cid)
            if pos is not None:
                info["position_m"] = [float(pos[0]), float(pos[1])]
            ident = replace(ident, info=info)
        out.append((row, ident if run.keep else None))
    return out


def run_files(jobs, run: Run) -> list:
    """The rows of a list of files (one task of a worker)."""
    return [_one_file(j, run) for j in jobs]


def _tasks(jobs: list, workers: int) -> list[list]:
    """Jobs grouped so that each worker gets about 16 tasks (the last ones
    then leave a worker idle for little time), at most 64 files each."""
    size = max(1, min(64, len(jobs) // max(1, 16 * workers)))
    return [jobs[i:i + size] for i in range(0, len(jobs), size)]


def _preload(tasks, run: Run) -> None:
    """Import here what the workers will need, before they are forked: each
    would otherwise import it again (afmformats alone takes a fraction of a
    second)."""
    import importlib
    import importlib.util
    from .reading import AFM_SUFFIXES
    names = []
    if any(Path(j.path).suffix.lower() in AFM_SUFFIXES for t in tasks for j in t) and \
            importlib.util.find_spec("afmformats") is not None:
        names.append("afmformats.formats.fmt_jpk")
    if run.sensor is not None:  # the voltage route's force estimates
        names += [f"{__package__.rpartition('.')[0]}.{m}" for m in
                  ("beam.modes", "readout", "estimation")]
    for name in names:
        importlib.import_module(name)


def _worker_start() -> None:
    """A worker leaves Ctrl-C and SIGTERM to the parent, which stops the pool
    (the running tasks finish, the queued ones are dropped). A worker that
    took a group's Ctrl-C itself could stop between a task's result and its
    handing over, and leave the pool waiting for it forever."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _local_pool(tasks, run, workers: int):
    limit = workers * _IN_FLIGHT_PER_WORKER
    _preload(tasks, run)
    ex = concurrent.futures.ProcessPoolExecutor(max_workers=workers, initializer=_worker_start)
    try:
        pending, it = set(), iter(tasks)
        for _, task in zip(range(limit), it):
            pending.add(ex.submit(run_files, task, run))
        while pending:
            done, pending = concurrent.futures.wait(
                pending, return_when=concurrent.futures.FIRST_COMPLETED)
            for fut in done:
                yield fut.result()
                nxt = next(it, None)
                if nxt is not None:
                    pending.add(ex.submit(run_files, nxt, run))
    finally:  # an interrupt: drop the tasks not started, wait for the running ones
        ex.shutdown(wait=True, cancel_futures=True)


def _dask(tasks, run, scheduler):
    from ..cluster import dask_client
    with dask_client(scheduler, what="characterize") as (distributed, client):
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
        limit = n_workers * _IN_FLIGHT_PER_WORKER
        shared = client.scatter(run, broadcast=True)
        it = iter(tasks)
        first = [client.submit(run_files, t, shared, pure=False) for _, t in
                 zip(range(limit), it)]
        queue = distributed.as_completed(first)
        for fut in queue:
            yield fut.result()
            fut.release()
            nxt = next(it, None)
            if nxt is not None:
                queue.add(client.submit(run_files, nxt, shared, pure=False))


@dataclass(frozen=True)
class BatchResult(Result):
    """The identifications of many curves."""

    # Identification of each curve in id order (file order, then curve order
    # within a file; info["curve_id"] and info["position_m"] name each); empty
    # when the rows streamed to a results file without being kept
    curves: list = field(default_factory=list)
    options: FitOptions | None = None
    extra: dict = field(default_factory=dict)  # counts of the run, in the summary
    # the table (.results_file), column -> (n_curves,) in id order; from curves if None
    rows: dict | None = None
    units: dict | None = None  # SI unit of each column of rows

    def __post_init__(self):
        if self.rows is None:
            units = row_units(self.curves[0].units if self.curves else {})
            rows = [row_of(c, curve_id=c.info.get("curve_id", f"{c.source}:0"),
                           file=c.source, index=0) for c in self.curves]
            object.__setattr__(self, "rows", _stack(rows, units))
            object.__setattr__(self, "units", units)

    @classmethod
    def from_results(cls, path, *, options: FitOptions | None = None, keep=None,
                     extra: dict | None = None, order: dict | None = None) -> "BatchResult":
        """The batch of a results file (or a ``curves.csv``), in id order.

        ``keep``: a mapping file -> input hash; only the rows of those files
        with that hash are taken (the current ones of a resumed run). A
        curve found twice keeps its last row. ``order``: file -> rank (the
        run's file order; default by name).
        """
        cols, units = read_results(path)
        last = {}
        for j, (cid, f, h) in enumerate(zip(cols["curve_id"], cols["file"],
                                             cols["input_hash"])):
            if keep is None or keep.get(f) == h:
                last[cid] = j
        idx = np.array([last[c] for c in sorted(last, key=lambda c: _rank(c, order))], dtype=int)
        rows = {n: v[idx] for n, v in cols.items()}
        return cls(curves=[], options=options, extra=dict(extra or {}), rows=rows,
                   units=units)

    @property
    def n_curves(self) -> int:
        return int(self.rows["status"].size)

    @property
    def key(self) -> str:
        for k in ("youngs_modulus", "reduced_modulus", "stiffness"):
            if k in self.rows:
                return k
        return "stiffness"

    def ok_mask(self) -> np.ndarray:
        """True for the curves fitted (flagged ones included), shape (n_curves,)."""
        return np.array([s == "ok" for s in self.rows["status"]], dtype=bool)

    def ok(self) -> list:
        """The Identification objects of the curves fitted (those kept)."""
        return [c for c in self.curves if c.ok]

    def quantity(self) -> tuple[str, np.ndarray, str]:
        """(name, values over the curves fitted, SI unit) of the main quantity."""
        k = self.key
        vals = self.rows[k][self.ok_mask()] if k in self.rows else np.zeros(0)
        return k, np.asarray(vals, float), self.units.get(k, "")

    def positions(self) -> tuple[np.ndarray, np.ndarray]:
        """(xy [m] of shape (n, 2), mask of shape (n_curves,)) of the curves with
        a grid position."""
        xy = np.column_stack([self.rows["position_x"], self.rows["position_y"]]) \
            if self.n_curves else np.zeros((0, 2))
        mask = np.all(np.isfinite(xy), axis=1)
        return xy[mask], mask

    def summary(self) -> dict:
        """Counts, and the statistics of the main quantity over curves fitted."""
        ok = self.ok_mask()
        key, vals, unit = self.quantity()
        reasons = Counter()
        for src, st in zip(self.rows["source"][~ok], self.rows["status"][~ok]):
            r = st[len("failed: "):]
            reasons[r.split(":")[-1].strip() if r.startswith(src) else r] += 1
        flagged = [fl.split(";") for fl in self.rows["flags"][ok] if fl != "none"]
        n_flagged, flags = len(flagged), Counter(name for names in flagged for name in names)
        stats = {}
        if vals.size:
            q1, med, q3 = np.percentile(vals, [25, 50, 75])
            stats = {"median": med, "mean": float(np.mean(vals)), "q1": q1, "q3": q3,
                     "min": float(np.min(vals)), "max": float(np.max(vals))}
        return to_jsonable({"n_curves": self.n_curves, "n_ok": int(ok.sum()),
                            "n_failed": int((~ok).sum()), "n_flagged": n_flagged,
                            "quantity": key, "unit": unit or None, "statistics": stats,
                            "failures": dict(reasons), "flags": dict(flags),
                            **{k: v for k, v in self.extra.items() if k not in _RUN_KEYS}})

    def curve_dicts(self) -> list[dict]:
        """One JSON object per curve, from the rows."""
        vkeys = [k for k in self.rows if f"{k}_sd" in self.rows]
        out = []
        for j in range(self.n_curves):
            r = {n: v[j] for n, v in self.rows.items()}
            pos = [r["position_x"], r["position_y"]]
            out.append({"curve_id": r["curve_id"], "source": r["source"],
                        "status": r["status"],
                        "values": {k: r[k] for k in vkeys},
                        "uncertainties": {k: r[f"{k}_sd"] for k in vkeys},
                        "units": {k: self.units[k] for k in vkeys},
                        "quality": {"score": r["quality_score"],
                                    "flags": [] if r["flags"] == "none"
                                    else r["flags"].split(";")},
                        "n_points": int(r["n_points"]),
                        "position_m": pos if np.all(np.isfinite(pos)) else None,
                        "fit_range_m": [r["fit_range_lo"], r["fit_range_hi"]]})
        return out

    def to_dict(self) -> dict:
        """The summary, and every curve while there are at most
        ``MAX_JSON_CURVES`` (beyond, the curves are in ``curves.csv`` alone)."""
        out = {"summary": self.summary()}
        if self.n_curves <= MAX_JSON_CURVES:
            out["curves"] = to_jsonable(self.curve_dicts())
        return out

    def columns(self) -> dict:
        """One row per curve (curves.csv; units in :meth:`column_units`)."""
        return dict(self.rows)

    def column_units(self) -> dict:
        return dict(self.units)

    def identification(self, cid: str, sensor=None, *, data=None) -> Identification:
        """The :class:`Identification` of one curve, with its fitted points:
        the one kept, else the curve read again from ``data`` (the batch's
        ``--data``) and identified with the batch's options (the same
        result, since a curve's identification depends on it alone)."""
        for c in self.curves:
            if c.info.get("curve_id") == cid:
                return c
        root = data if data is not None else self.extra.get("data")
        if root is None:
            raise IdentificationError(f"curve {cid!r}: the batch kept no curves; give data=")
        name, _, index = cid.rpartition(":")
        sources = find_sources(root)
        path = sources.root / name if not sources.single else sources.files[0]
        run = Run(sensor=sensor, options=self.options, prep=self.extra.get("prep", {}))
        job = _Job(path=str(path), name=name, input_hash="")
        for row, ident in _one_file(job, run):
            if row["curve_id"] == cid:
                return ident
        raise IdentificationError(f"curve {cid!r} is not in {name}")

    def plot(self, **options):
        from ..plotting.characterization import plot_batch_histogram
        return plot_batch_histogram(self)

    def report(self, path, *, settings: dict | None = None):
        """Write the force-map report, one self-contained HTML file
        (:mod:`piezocantilever.plotting.report`; needs the ``report`` extra)."""
        from ..plotting.report import write_report
        return write_report(self, path, settings=settings)

    def has_map(self) -> bool:
        _, mask = self.positions()
        return int((mask & self.ok_mask()).sum()) >= 2


def _rank(cid: str, order: dict | None):
    """A curve id's sort key: its file's rank in ``order`` (by name when None), then its index."""
    name, _, index = cid.rpartition(":")
    i = int(index) if index.isdigit() else 0
    return (order.get(name, -1), i) if order is not None else (name, i)


def _stack(rows: list[dict], units: dict) -> dict:
    return {n: np.array([r[n] for r in rows], dtype=column_kind(n)) for n in units}


def _jobs(sources: Sources, settings_hash: str, done: dict) -> tuple[list, dict]:
    """(jobs of the files still to do, file -> input hash of every file)."""
    jobs, hashes = [], {}
    for p in sources.files:
        name = sources.name(p)
        try:
            h = f"{settings_hash}-{fingerprint(p)}"
        except OSError:  # vanished or unreadable: its reader says so in its row
            h = f"{settings_hash}-unreadable"
        hashes[name] = h
        if done.get(name) != h:
            jobs.append(_Job(path=str(p), name=name, input_hash=h))
    return jobs, hashes


def _done_files(results, resume: bool) -> dict:
    """file -> input hash of the files a results file already holds."""
    if results is None or not resume or not Path(results).is_file():
        return {}
    cols, _ = read_results(results)
    return dict(zip(cols["file"], cols["input_hash"]))


def _stream(tasks, run: Run, workers: int, scheduler):
    if scheduler is not None:
        return _dask(tasks, run, scheduler)
    if workers <= 1:
        return (run_files(task, run) for task in tasks)
    return _local_pool(tasks, run, workers)


def identify_many(path, sensor, options: FitOptions, *, units=None, columns=None,
                  force_estimate="auto", base_sign="auto", force_sign: int = 1,
                  spring_constant=None, workers: int | None = None, scheduler=None,
                  results=None, resume: bool = False, keep_curves: bool | None = None,
                  show_progress: bool = True) -> BatchResult:
    """Identify every curve under ``path`` (a folder, a glob pattern, or one
    file of many curves; module docstring).

    Parameters
    ----------
    units, columns : str or dict, optional
        Units and names of the record columns (:func:`.reading.read_curves`).
    workers : int, optional
        Processes to share the files among (default: the CPUs available;
        one for fewer than 8 files). Ignored with ``scheduler``.
    scheduler : str or distributed.Client, optional
        Run on this Dask cluster (:func:`piezocantilever.cluster.dask_client`).
    results : path-like, optional
        Append each file's rows to this results file as it finishes
        (:mod:`.results_file`); the batch is then read back from it.
    resume : bool
        Keep the rows ``results`` already holds for files unchanged (same
        size and modification time) under the same options; do the rest.
    keep_curves : bool, optional
        Keep every curve's :class:`Identification` (its fitted points) in
        memory; default: when there is no results file.
    show_progress : bool
        A progress bar on stderr, curves per second and the time left.
    """
    sources = find_sources(path)
    prep = {"units": units, "columns": columns, "force_estimate": force_estimate,
            "base_sign": base_sign, "force_sign": force_sign,
            "spring_constant": spring_constant}
    settings_hash = options_hash({"options": asdict(options), "prep": prep})
    keep = (results is None) if keep_curves is None else bool(keep_curves)
    run = Run(sensor=sensor, options=options, prep=prep, keep=keep)
    jobs, hashes = _jobs(sources, settings_hash, _done_files(results, resume))
    if scheduler is None:
        if workers is None:
            from ..cluster import usable_cores
            workers = usable_cores()
        if int(workers) < 1:
            raise ParameterError(f"workers = {workers!r} must be 1 or more")
        workers = 1 if len(jobs) < _PARALLEL_MIN_FILES else int(workers)
    order = {sources.name(p): i for i, p in enumerate(sources.files)}
    extra = {"n_files": len(sources.files), "workers": workers if scheduler is None else "dask",
             "resumed_files": len(sources.files) - len(jobs), "data": str(path), "prep": prep}
    units_row = row_units(failed(options, None, "").units)
    kept, rows = [], []
    with (ResultsWriter(results, units_row, append=resume) if results is not None
          else contextlib.nullcontext()) as writer, _progress(len(jobs), show_progress) as done:
        for task_rows in _stream(_tasks(jobs, workers or 1), run, workers or 1, scheduler):
            for file_rows in task_rows:
                if writer is not None:
                    writer.write_many([r for r, _ in file_rows])
                else:
                    rows.extend(r for r, _ in file_rows)
                kept.extend(i for _, i in file_rows if i is not None)
                done(len(file_rows))
    kept.sort(key=lambda c: _rank(c.info["curve_id"], order))
    if results is not None:
        return replace(BatchResult.from_results(results, options=options, keep=hashes,
                                                extra=extra, order=order), curves=kept)
    rows.sort(key=lambda r: _rank(r["curve_id"], order))
    return BatchResult(curves=kept, options=options, extra=extra, rows=_stack(rows, units_row),
                       units=units_row)


@contextlib.contextmanager
def _progress(n_files: int, show: bool):
    """A bar over curves, its total estimated from the curves per file so far;
    yields ``file_done(n_curves)``."""
    from ..progress import progress
    bar = progress(total=n_files, desc="characterize", unit="curve") if show else None
    done = [0, 0]  # files, curves

    def file_done(n_curves: int) -> None:
        done[0], done[1] = done[0] + 1, done[1] + n_curves
        if bar is not None:
            bar.total = max(done[1], round(done[1] / done[0] * n_files))
            bar.update(n_curves)
    try:
        yield file_done
    finally:
        if bar is not None:
            bar.close()
