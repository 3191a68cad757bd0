"""Many curves: a folder of records, or files holding many curves
(docs/theory.md section 13).

Every curve is identified on its own; one that cannot be (unreadable,
refused, no contact) gets a failed row with the reason and the batch goes
on. Files are shared among worker processes (``concurrent.futures``) when
there are enough of them to pay for starting the workers.
"""

from __future__ import annotations

import concurrent.futures
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..results import Result
from .errors import IdentificationError
from ..io.jsonio import to_jsonable
from .fit import identify_curve
from .options import FitOptions
from .result import Identification, failed
from .records import AFM_SUFFIXES, CURVE_SUFFIXES, prepare_curve, read_curves

__all__ = ["BatchResult", "identify_many", "list_sources"]

_PARALLEL_MIN_FILES = 8


def list_sources(path) -> list[Path]:
    """The record files of a folder (sorted by name), or the file itself."""
    p = Path(path)
    if p.is_dir():
        files = sorted(q for q in p.iterdir() if q.is_file() and not q.name.startswith(".")
                       and q.suffix.lower() in CURVE_SUFFIXES + AFM_SUFFIXES)
        if not files:
            raise IdentificationError(f"folder {str(p)!r} holds no records ("
                                      f"{', '.join(CURVE_SUFFIXES + AFM_SUFFIXES)})")
        return files
    if not p.is_file():
        raise IdentificationError(f"--data {str(p)!r} is neither a file nor a folder")
    return [p]


def _one_file(path: Path, sensor, options: FitOptions, prep: dict) -> list[Identification]:
    """Every curve of one file; failures become failed rows."""
    try:
        raws = read_curves(path, units=prep.get("units"))
    except ValueError as exc:
        return [failed(options, None, str(exc), info={"source": path.name})]
    out = []
    for raw in raws:
        try:
            curve = prepare_curve(raw, sensor, force_estimate=prep.get("force_estimate", "auto"),
                                  base_sign=prep.get("base_sign", "auto"),
                                  force_sign=prep.get("force_sign", 1),
                                  spring_constant=prep.get("spring_constant"))
            ident = identify_curve(curve, options)
        except ValueError as exc:
            ident = failed(options, None, str(exc), info={"source": raw.source})
        out.append(ident)
    return out


def _chunk(args):
    paths, sensor, options, prep = args
    return [_one_file(p, sensor, options, prep) for p in paths]


@dataclass(frozen=True)
class BatchResult(Result):
    """The identifications of many curves.

    Attributes
    ----------
    curves : list of Identification
        In file order, then curve order within a file.
    options : FitOptions
    """

    curves: list
    options: FitOptions
    extra: dict = field(default_factory=dict)

    @property
    def key(self) -> str:
        units = self.curves[0].units if self.curves else {}
        for k in ("youngs_modulus", "reduced_modulus", "stiffness"):
            if k in units:
                return k
        return "stiffness"

    def ok(self) -> list:
        return [c for c in self.curves if c.ok]

    def summary(self) -> dict:
        """Counts, and the statistics of the main quantity over curves fitted."""
        ok = self.ok()
        vals = np.array([c.values[self.key] for c in ok], float)
        reasons = {}
        for c in self.curves:
            if not c.ok:
                r = c.status[len("failed: "):]
                head = r.split(":")[-1].strip() if r.startswith(c.source) else r
                reasons[head] = reasons.get(head, 0) + 1
        flags = {}
        for c in ok:
            for fl in c.quality.get("flags", []):
                flags[fl] = flags.get(fl, 0) + 1
        stats = {}
        if vals.size:
            q1, med, q3 = np.percentile(vals, [25, 50, 75])
            stats = {"median": med, "mean": float(np.mean(vals)), "q1": q1, "q3": q3,
                     "min": float(np.min(vals)), "max": float(np.max(vals))}
        return to_jsonable({"n_curves": len(self.curves), "n_ok": len(ok),
                       "n_failed": len(self.curves) - len(ok), "quantity": self.key,
                       "unit": self.curves[0].units.get(self.key) if self.curves else None,
                       "statistics": stats, "failures": reasons, "flags": flags,
                       **self.extra})

    def to_dict(self) -> dict:
        return {"curves": [c.to_dict() for c in self.curves], "summary": self.summary()}

    def columns(self) -> dict:
        """One row per curve (curves.csv; units in :meth:`column_units`): words for
        source, status and flags."""
        units = self.curves[0].units if self.curves else {}
        cols = {"source": np.array([c.source for c in self.curves], dtype=object),
                "status": np.array([c.status for c in self.curves], dtype=object)}
        for k in units:
            cols[k] = np.array([_num(c.values.get(k)) for c in self.curves])
            cols[f"{k}_sd"] = np.array([_num(c.uncertainties.get(k)) for c in self.curves])
        cols["quality_score"] = np.array([float(c.quality.get("score", 0.0))
                                          for c in self.curves])
        cols["flags"] = np.array([";".join(c.quality.get("flags", [])) or "none"
                                  for c in self.curves], dtype=object)
        cols["n_points"] = np.array([int(c.n_points) for c in self.curves])
        pos = [c.info.get("position_m") for c in self.curves]
        if any(p is not None for p in pos):
            cols["position_x"] = np.array([p[0] if p else math.nan for p in pos])
            cols["position_y"] = np.array([p[1] if p else math.nan for p in pos])
        return cols

    def column_units(self) -> dict:
        units = self.curves[0].units if self.curves else {}
        out = {}
        for k, u in units.items():
            out[k] = out[f"{k}_sd"] = u
        out["position_x"] = out["position_y"] = "m"
        return {k: out.get(k, "") for k in self.columns()}

    def plot(self, **options):
        from ..plotting.characterization import plot_batch_histogram
        return plot_batch_histogram(self)

    def has_map(self) -> bool:
        return sum(c.info.get("position_m") is not None for c in self.ok()) >= 2


def _num(v):
    return math.nan if v is None else float(v)


def identify_many(path, sensor, options: FitOptions, *, units=None, force_estimate="auto",
                  base_sign="auto", force_sign: int = 1, spring_constant=None,
                  workers: int | None = None, show_progress: bool = True) -> BatchResult:
    """Identify every curve under ``path`` (a folder, or one file of many curves).

    Parameters
    ----------
    workers : int, optional
        Processes to share the files among (default: the CPUs available;
        one for fewer than 8 files).
    show_progress : bool
        A progress bar on stderr (silent off a terminal).
    """
    files = list_sources(path)
    prep = {"units": units, "force_estimate": force_estimate, "base_sign": base_sign,
            "force_sign": force_sign, "spring_constant": spring_constant}
    from ..progress import progress
    if workers is None:
        from ..cluster import usable_cores
        workers = usable_cores()
    if len(files) < _PARALLEL_MIN_FILES:
        workers = 1
    results: list = []
    if workers <= 1:
        for p in (progress(files, total=len(files), desc="characterize") if show_progress
                  else files):
            results.extend(_one_file(p, sensor, options, prep))
    else:
        # small chunks: the last ones leave a worker idle for less time
        n_chunks = min(len(files), workers * 16)
        chunks = [files[i::n_chunks] for i in range(n_chunks)]
        order = {p: i for i, p in enumerate(files)}
        by_file: dict = {}
        with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as ex:
            futs = {ex.submit(_chunk, (c, sensor, options, prep)): c for c in chunks}
            done = concurrent.futures.as_completed(futs)
            done_iter = progress(done, total=len(futs), desc="characterize") \
                if show_progress else done
            for fut in done_iter:
                c = futs[fut]
                for p, res in zip(c, fut.result()):
                    by_file[order[p]] = res
        for i in range(len(files)):
            results.extend(by_file[i])
    return BatchResult(curves=results, options=options,
                       extra={"n_files": len(files), "workers": workers})
