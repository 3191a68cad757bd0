"""The force-map report: one self-contained HTML file of a batch
(``characterize --data DIR --report report.html``,
:meth:`~piezocantilever.characterization.BatchResult.report`).

The page holds the map of a quantity (the main modulus or stiffness, the
contact point or the quality score), its histogram over the accepted
curves with the median and the interquartile range, a sortable and
filterable table of every curve (failed ones with their reason), the view
of one curve with its fit, and the run (options, version, counts). It
needs no server and no network: Plotly.js, the page's script and its style
are inlined. The numbers are the batch's own (its rows, those of
``curves.csv``); the browser fits nothing. The curve view draws the points
of each curve's :class:`~piezocantilever.characterization.Identification`,
about 500 of its record; a batch that kept none (rows streamed to a results
file) has each curve identified again, from the batch's data, for its view.

Elements a script can rely on: ``id="curve-table"`` (each row has
``data-curve-id``), ``id="map"`` (each curve with a position is a cell
element with ``data-curve-id``, failed ones included), ``id="curve-view"``
(``data-curve-id`` of the curve shown) and ``id="run-summary"``
(``data-n-curves``, ``data-n-ok``, ``data-n-failed``, ``data-n-flagged``;
"ok" counts the curves fitted, flagged ones included).

Needs the ``report`` extra (Plotly).
"""

from __future__ import annotations

import html
import json
import math
from collections import Counter
from dataclasses import asdict
from importlib import resources
from pathlib import Path
from string import Template

import numpy as np

from ._base import format_value, si_scale
from .report_figures import (curve_figure, curve_traces, histogram_figure, map_figure,
                             map_layout, require_report)

__all__ = ["report_html", "write_report", "require_report"]

_NAMES = {"youngs_modulus": "Young's modulus E", "reduced_modulus": "reduced modulus E*",
          "stiffness": "sample stiffness k_s", "damping": "sample damping c_s",
          "contact_point": "contact point δ0", "baseline_offset": "baseline offset b0",
          "baseline_slope": "baseline slope b1", "quality_score": "quality score"}


class _Rows:
    """The batch's table (:attr:`BatchResult.rows`, the rows of curves.csv),
    with the words the page needs, and each curve's kept identification."""

    def __init__(self, batch):
        self.batch = batch
        self.cols = batch.columns()
        self.units = batch.column_units()
        self.ids = [str(i) for i in self.cols["curve_id"]]
        self.flags = [[] if f == "none" else str(f).split(";") for f in self.cols["flags"]]
        self.status = np.array([("flagged" if fl else "ok") if st == "ok" else "failed"
                                for st, fl in zip(self.cols["status"], self.flags)], dtype=object)
        self.reasons = ["" if st == "ok" else str(st)[len("failed: "):]
                        for st in self.cols["status"]]
        self.px = np.asarray(self.cols["position_x"], float)
        self.py = np.asarray(self.cols["position_y"], float)
        key = batch.key
        self.quantities = [(key, self.units.get(key, "")), ("contact_point", "m"),
                           ("quality_score", "")]
        self.value_keys = [k for k in self.cols if f"{k}_sd" in self.cols]
        self.kept = {c.info.get("curve_id"): c for c in batch.curves}
        if len(batch.curves) == len(self.ids) and not set(self.ids) <= set(self.kept):
            # the rows were made from these curves, in their order
            self.kept = dict(zip(self.ids, batch.curves))

    def identification(self, i: int):
        """The :class:`Identification` of row ``i`` with its fitted points: the
        one the batch kept, else the curve identified again from the batch's
        data (None when it cannot be)."""
        cid = self.ids[i]
        if cid in self.kept:
            return self.kept[cid]
        if self.status[i] == "failed" or self.batch.extra.get("data") is None:
            return None
        from ..errors import PiezocantileverError
        try:
            return self.batch.identification(cid)
        except PiezocantileverError:
            return None

    def counts(self) -> dict:
        n = Counter(self.status)
        return {"n-curves": len(self.ids), "n-ok": len(self.ids) - n["failed"],
                "n-failed": n["failed"], "n-flagged": n["flagged"]}

    def scaled(self, key: str, unit: str):
        """(values of the accepted curves' rows in display units, NaN for
        failed ones; display unit)."""
        v = np.asarray(self.cols[key], float).copy()
        v[self.status == "failed"] = np.nan
        f, shown = si_scale(v[np.isfinite(v)] if np.isfinite(v).any() else [1.0], unit)
        return v * f, shown


def _figures(rows: _Rows) -> dict:
    import plotly.io as pio
    layout = map_layout(rows.px, rows.py)
    maps, hists = {}, {}
    for key, unit in rows.quantities:
        z, shown = rows.scaled(key, unit)
        label = _NAMES.get(key, key)
        maps[key] = json.loads(pio.to_json(map_figure(layout, z, status=rows.status,
                                                      label=label, unit=shown)))
        hists[key] = json.loads(pio.to_json(histogram_figure(z, label=label, unit=shown)))
    return {"maps": maps, "hists": hists, "cells": layout.cells(rows.ids),
            "dx": layout.dx, "dy": layout.dy, "map_note": layout.note}


def _scales(idents):
    """Display factors of indentation, force and residual over the curves."""
    def scale(arrays, unit: str, default: float):
        peak = max([0.0] + [float(np.nanmax(np.abs(a))) for a in arrays if np.size(a)])
        return si_scale([peak or default], unit)
    return (scale([(c.curve or {}).get("indentation", c.indentation) for c in idents], "m", 1e-6),
            scale([(c.curve or {}).get("force", c.force) for c in idents], "N", 1e-9),
            scale([c.residuals for c in idents], "N", 1e-9))


def _curve_text(rows: _Rows, i: int, ident, d_f: float, d_u: str) -> str:
    """The curve view's text, from the curve's row: the fitted values with
    units and 1 sigma, quality score and flags, or the reason it failed."""
    e = html.escape
    cols = rows.cols
    parts = [f"<h3>{e(rows.ids[i])}</h3>"]
    if rows.status[i] == "failed":
        parts.append(f"<p class='status failed'>failed: {e(rows.reasons[i])}</p>")
    else:
        flags = rows.flags[i]
        parts.append(f"<p class='status {rows.status[i]}'>{rows.status[i]}; "
                     f"quality score <b>{float(cols['quality_score'][i]):.2f}</b>; flags: "
                     f"{e(', '.join(flags)) if flags else 'none'}</p>")
        parts.append(f"<ul class='values'>{_values(rows, i)}</ul>")
        lo, hi = float(cols["fit_range_lo"][i]), float(cols["fit_range_hi"][i])
        parts.append(f"<p>fitted {int(cols['n_points'][i])} points, indentation "
                     f"{lo * d_f:.4g} to {hi * d_f:.4g} {e(d_u)} "
                     f"({e(rows.batch.options.model)}, {e(rows.batch.options.segment)})</p>")
    if math.isfinite(rows.px[i]) and math.isfinite(rows.py[i]):
        parts.append(f"<p>position x = {e(format_value(float(rows.px[i]), 'm'))}, y = "
                     f"{e(format_value(float(rows.py[i]), 'm'))}</p>")
    if ident is None and rows.status[i] != "failed":
        parts.append("<p class='note'>The curve's points were not kept by this run.</p>")
    for note in (ident.notes if ident is not None else ()):
        parts.append(f"<p class='note'>{e(str(note))}</p>")
    return "".join(parts)


def _values(rows: _Rows, i: int) -> str:
    """The fitted values of row ``i`` with their 1 sigma and units, as list items."""
    shown = {k: (v, _number(v, rows.units.get(k, ""), float(rows.cols[f"{k}_sd"][i])))
             for k in rows.value_keys for v in [float(rows.cols[k][i])] if math.isfinite(v)}
    return "".join(f"<li><span class='name'>{html.escape(_NAMES.get(k, k))}</span> "
                   f"<span class='value' data-key='{k}' data-value='{v!r}'>"
                   f"{html.escape(text)}</span></li>" for k, (v, text) in shown.items())


def _curves(batch, rows: _Rows) -> dict:
    """The curve view's figure and every curve's data (packed) and text."""
    import plotly.io as pio
    idents = [rows.identification(i) for i in range(len(rows.ids))]
    (d_f, d_u), (f_f, f_u), (r_f, r_u) = _scales([c for c in idents if c is not None and c.ok])
    fig = curve_figure(d_unit=d_u, f_unit=f_u, r_unit=r_u, model=batch.options.model)
    data = {}
    for i, (cid, ident) in enumerate(zip(rows.ids, idents)):
        plot = ident is not None and ident.ok
        item = {"html": _curve_text(rows, i, ident, d_f, d_u), "ok": plot}
        if plot:
            item["t"] = curve_traces(ident, d_f=d_f, f_f=f_f, r_f=r_f)
            item["fr"] = [float(v) * d_f for v in ident.fit_range_m]
        data[cid] = item
    return {"curve_fig": json.loads(pio.to_json(fig)), "curves": data}


def _cell(value: float, shown: str, cls: str = "") -> str:
    v = "" if not math.isfinite(value) else repr(float(value))
    c = f" class='{cls}'" if cls else ""
    return f"<td data-value='{v}'{c}>{html.escape(shown)}</td>"


def _number(v: float, unit: str, sd=None) -> str:
    return format_value(v, unit, uncertainty=sd) if math.isfinite(v) else ""


def _table(rows: _Rows) -> str:
    """The table of curves, one row per curve with ``data-curve-id``."""
    key, unit = rows.quantities[0]
    head = [("curve", "text"), ("status", "text"), (_NAMES.get(key, key), "num"),
            ("contact point", "num"), ("quality score", "num"), ("flags", "num"),
            ("points", "num"), ("reason", "text")]
    e = html.escape
    th = "".join(f"<th data-sort='{k}' title='sort'>{e(h)}</th>" for h, k in head)
    cols = rows.cols
    body = []
    for i, cid in enumerate(rows.ids):
        flags, st, reason = rows.flags[i], rows.status[i], e(rows.reasons[i])
        score, n = float(cols["quality_score"][i]), float(cols["n_points"][i])
        values = [_cell(float(cols[k][i]), _number(float(cols[k][i]), u,
                                                   float(cols[f"{k}_sd"][i])))
                  for k, u in ((key, unit), ("contact_point", "m"))]
        tds = [f"<td data-value='{e(cid)}'>{e(cid)}</td>",
               f"<td data-value='{st}' class='st {st}'>{st}</td>", *values,
               _cell(score, "" if st == "failed" else f"{score:.2f}"),
               f"<td data-value='{len(flags)}' class='flags'>{e(', '.join(flags))}</td>",
               _cell(n, str(int(n))),
               f"<td data-value='{reason}' class='reason' title='{reason}'>{reason}</td>"]
        body.append(f"<tr data-curve-id='{e(cid)}' data-status='{st}' "
                    f"data-flags='{e(' '.join(flags))}'>{''.join(tds)}</tr>")
    return (f"<table id='curve-table'><thead><tr>{th}</tr></thead>"
            f"<tbody>{''.join(body)}</tbody></table>")


def _reasons(rows: _Rows) -> list:
    """(reason, count) of the failed curves, most frequent first. A reason is
    counted by its first clause (``no contact reached``), without the
    figures that follow it and without the file name a read error starts with."""
    counts: Counter = Counter()
    for st, text, name in zip(rows.status, rows.reasons, map(str, rows.cols["file"])):
        if st == "failed":
            if name and text.startswith(name):
                text = text[len(name):].lstrip(":0123456789 ")
            counts[text.split(":")[0].strip() or text] += 1
    return sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))


def _summary(batch, rows: _Rows, settings) -> dict:
    """The run's part of the page: counts, failures by reason, flags, options,
    version (the template's ``run-summary``)."""
    from .. import __version__
    e = html.escape
    counts = rows.counts()
    lines = [f"<tr><th>{h}</th><td>{counts[k]}</td></tr>" for h, k in (
        ("curves", "n-curves"), ("accepted (fitted)", "n-ok"),
        ("of which flagged", "n-flagged"), ("failed", "n-failed"))]
    lines += [f"<tr class='reason'><th>failed: {e(reason)}</th><td>{n}</td></tr>"
              for reason, n in _reasons(rows)]
    lines += [f"<tr class='flag'><th>flag: {e(str(flag))}</th><td>{n}</td></tr>" for flag, n
              in sorted(batch.summary().get("flags", {}).items(), key=lambda kv: -kv[1])]
    return {"counts": " ".join(f"data-{k}='{v}'" for k, v in counts.items()),
            "version": e(__version__), "model": e(batch.options.model),
            "segment": e(batch.options.segment), "count_rows": "".join(lines),
            "options": "".join(f"<tr><th>{e(k)}</th><td>{e(json.dumps(v))}</td></tr>"
                               for k, v in asdict(batch.options).items()),
            "settings": "" if not settings else (
                f"<details><summary>settings of the run</summary><pre>"
                f"{e(json.dumps(settings, indent=1, default=str))}</pre></details>")}


def _asset(name: str) -> str:
    return resources.files(__package__).joinpath("report_assets", name).read_text("utf-8")


def report_html(batch, *, settings: dict | None = None, title: str | None = None) -> str:
    """The report of ``batch`` (a :class:`~piezocantilever.characterization.BatchResult`)
    as the text of one self-contained HTML page (module docstring), with the
    run's ``settings`` shown as written (the CLI passes its ``config``) and
    ``title`` (default: the number of curves and the law)."""
    require_report()
    from plotly.offline import get_plotlyjs
    rows = _Rows(batch)
    data = dict(_figures(rows), **_curves(batch, rows))
    data["first"] = next((i for i, s in zip(rows.ids, rows.status) if s != "failed"),
                         rows.ids[0] if rows.ids else None)
    title = html.escape(title or f"{len(rows.ids)} force curves, {batch.options.model} law")
    keys = "".join(f"<option value='{k}'>{html.escape(_NAMES.get(k, k))}</option>"
                   for k, _ in rows.quantities)
    # JSON safe inside a <script> element
    script = json.dumps(data, separators=(",", ":"), allow_nan=False, default=float)
    page = Template("".join(_asset("report.html").splitlines()))
    flags = "".join(f"<option value='{html.escape(f)}'>{html.escape(f)}</option>"
                    for f in sorted({f for fl in rows.flags for f in fl}))
    return "<!DOCTYPE html>\n" + page.substitute(
        title=title, css=_asset("report.css"), plotly=get_plotlyjs(), keys=keys,
        **_summary(batch, rows, settings), map_note=html.escape(data["map_note"]),
        flags=flags, table=_table(rows),
        data=script.replace("</", "<\\/").replace("<!--", "<\\!--"),
        js=_asset("report.js")) + "\n"


def write_report(batch, path, *, settings: dict | None = None,
                 title: str | None = None) -> Path:
    """Write :func:`report_html` to ``path`` (atomically); returns the path."""
    from ..io.outputs import atomic_write
    text = report_html(batch, settings=settings, title=title)
    with atomic_write(path, "wb", flag="report") as fh:
        fh.write(text.encode("utf-8"))
    return Path(path)
