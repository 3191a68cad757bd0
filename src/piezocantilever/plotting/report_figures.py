"""The Plotly figures of the force-map report (:mod:`~piezocantilever.plotting.report`),
all built here from the batch's own numbers: the map of a quantity, its
histogram, and the curve view with each curve's record packed for the page
at about :data:`CURVE_POINTS` points, evenly spaced in its sample index.
"""

from __future__ import annotations

import base64
import math
from dataclasses import dataclass

import numpy as np

from ._base import COLORS, PALETTE, SEGMENTS, si_scale

__all__ = ["CURVE_POINTS", "MapLayout", "map_layout", "map_figure", "histogram_figure",
           "curve_figure", "curve_traces", "pack", "require_report"]

#: Points of a curve's record shown in the curve view.
CURVE_POINTS = 500
_LAW_POINTS = 100
_RESIDUAL_POINTS = 250
_FAILED = PALETTE["vermillion"]
_FLAGGED = PALETTE["black"]


def require_report() -> None:
    """Refuse, in one line naming the extra, when Plotly is not installed."""
    try:
        import plotly  # noqa: F401
    except ImportError:
        from ..errors import MissingDependencyError
        raise MissingDependencyError(
            "--report needs the optional report extra (pip install "
            "'piezocantilever[report]'): Plotly is not installed") from None


def _plotly():
    require_report()
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots
    return go, make_subplots


def pack(values) -> list | None:
    """``[offset, step, base64]``: an array as 16-bit steps above its least value.

    The page reads value = offset + step * n for each little-endian uint16
    n, and NaN for n = 65535. With 65534 steps over an array's range, the
    error is far below what a screen shows. None for an empty array.
    """
    a = np.asarray(values, float).ravel()
    if a.size == 0:
        return None
    finite = np.isfinite(a)
    lo, hi = (float(np.min(a[finite])), float(np.max(a[finite]))) if finite.any() else (0., 0.)
    step = (hi - lo) / 65534.0 if hi > lo else 1.0
    q = np.full(a.size, 65535, dtype="<u2")
    q[finite] = np.rint((a[finite] - lo) / step).astype("<u2")
    return [lo, step, base64.b64encode(q.tobytes()).decode("ascii")]


def _spread(n: int, m: int) -> np.ndarray:
    """At most ``m`` indices of ``range(n)``, evenly spaced, both ends kept."""
    return np.arange(n) if n <= m else np.unique(np.rint(np.linspace(0, n - 1, m)).astype(int))


@dataclass
class MapLayout:
    """Where each curve sits on the map, in display units."""

    x: np.ndarray  # (n_curves,) cell centres (NaN: no position)
    y: np.ndarray
    dx: float | None  # cell size (None: scattered positions, cells of the markers' size)
    dy: float | None
    grid: tuple | None  # the grid's column and row coordinates, when on a grid
    unit: str  # of the positions ("" for the index layout)
    note: str  # what the layout is, for the page

    def cells(self, ids) -> list:
        """``[id, x, y, j, k, r]`` of every curve with a position: curves at
        one position share its cell side by side (the j-th of k slices), so
        that each stays a cell of its own; ``r`` is the distance to the
        nearest other position (scattered positions: the page keeps a cell
        within half of it, so that cells do not overlap), 0 on a grid."""
        at: dict = {}
        for cid, a, b in zip(ids, self.x, self.y):
            if math.isfinite(a) and math.isfinite(b):
                at.setdefault((round(float(a), 9), round(float(b), 9)), []).append(cid)
        near = np.zeros(len(at))
        if self.grid is None and len(at) > 1:
            from scipy.spatial import cKDTree
            pts = np.array(list(at))
            near = cKDTree(pts).query(pts, k=2)[0][:, 1]
        return [[cid, a, b, j, len(group), float(r)]
                for ((a, b), group), r in zip(at.items(), near) for j, cid in enumerate(group)]


def _axis_grid(v: np.ndarray):
    """(coordinates, pitch) when ``v`` lies on an evenly spaced grid, else None."""
    u = np.unique(v)
    if u.size == 1:
        return u, None
    pitch = float(np.min(np.diff(u)))
    steps = (u - u[0]) / pitch
    if np.max(np.abs(steps - np.rint(steps))) > 1e-3 or steps[-1] > 4 * v.size:
        return None
    return u[0] + pitch * np.arange(int(round(steps[-1])) + 1), pitch


def map_layout(px, py) -> MapLayout:
    """The map of curves at positions ``px``, ``py`` [m], shape (n_curves,)
    (NaN where a curve has none): a grid when they lie on one, scattered
    cells otherwise, curves in file order on a square grid when none has a
    position."""
    px, py = np.asarray(px, float), np.asarray(py, float)
    have = np.isfinite(px) & np.isfinite(py)
    n = px.size
    if not have.any():
        cols = max(1, math.ceil(math.sqrt(n)))
        i = np.arange(n)
        return MapLayout((i % cols).astype(float), (i // cols).astype(float), 1.0, 1.0,
                         (np.arange(cols, dtype=float),
                          np.arange(math.ceil(n / cols), dtype=float)), "",
                         "No curve carries a position: the curves are laid out in file "
                         "order, row by row.")
    f, unit = si_scale(np.concatenate([px[have], py[have]]) - np.min(px[have]), "m")
    if not f > 0 or unit == "m" and np.ptp(px[have]) == 0 and np.ptp(py[have]) == 0:
        f, unit = 1e6, "µm"
    x, y = px * f, py * f
    # rounding to the display resolution absorbs the readers' float noise
    gx, gy = _axis_grid(np.round(x[have], 6)), _axis_grid(np.round(y[have], 6))
    missing = int(n - have.sum())
    note = f"{missing} curve(s) without a position are not on the map (see the table)." \
        if missing else ""
    if gx is not None and gy is not None:
        return MapLayout(x, y, gx[1] or gy[1] or 1.0, gy[1] or gx[1] or 1.0, (gx[0], gy[0]),
                         unit, note)
    # scattered positions: markers, and cells of the markers' size on screen
    return MapLayout(x, y, None, None, None, unit, note)


def map_figure(layout: MapLayout, z, *, status, label: str, unit: str):
    """A heat map of ``z`` (display units, NaN for failed curves) over the
    map, failed curves crossed and flagged ones ringed.

    ``status`` holds ``"ok"``, ``"flagged"`` or ``"failed"`` per curve.
    """
    go, _ = _plotly()
    z = np.asarray(z, float)
    status = np.asarray(status, dtype=object)
    title = f"{label} [{unit}]" if unit else label
    fig = go.Figure()
    cbar = {"title": {"text": title, "side": "right"}}
    if layout.grid is not None:
        gx, gy = layout.grid
        ix = np.rint((layout.x - gx[0]) / layout.dx)
        iy = np.rint((layout.y - gy[0]) / layout.dy)
        grid = np.full((gy.size, gx.size), np.nan)
        ok = np.isfinite(ix) & np.isfinite(iy) & (status != "failed")
        grid[iy[ok].astype(int), ix[ok].astype(int)] = z[ok]
        fig.add_trace(go.Heatmap(x=gx, y=gy, z=grid, colorscale="Viridis", colorbar=cbar,
                                 hoverinfo="skip", name=label))
    else:
        ok = np.isfinite(layout.x) & (status != "failed")
        fig.add_trace(go.Scatter(x=layout.x[ok], y=layout.y[ok], mode="markers", name=label,
                                 marker={"symbol": "square", "size": 12, "color": z[ok],
                                         "colorscale": "Viridis", "colorbar": cbar},
                                 hoverinfo="skip", showlegend=False))
    for word, symbol, color in (("failed", "x", _FAILED), ("flagged", "circle-open", _FLAGGED)):
        m = (status == word) & np.isfinite(layout.x)
        fig.add_trace(go.Scatter(x=layout.x[m], y=layout.y[m], mode="markers",
                                 name=f"{word} ({int(m.sum())})", hoverinfo="skip",
                                 marker={"symbol": symbol, "size": 9, "color": color,
                                         "line": {"width": 2, "color": color}}))
    fig.update_layout(
        xaxis={"title": {"text": f"position x [{layout.unit}]" if layout.unit else "column"},
               "constrain": "domain"},
        yaxis={"title": {"text": f"position y [{layout.unit}]" if layout.unit else "row"},
               "scaleanchor": "x", "scaleratio": 1, "constrain": "domain"},
        plot_bgcolor="#e8e8e8", margin={"l": 60, "r": 40, "t": 30, "b": 50}, height=460,
        legend={"orientation": "h", "y": 1.08, "x": 0}, dragmode=False,
        modebar={"orientation": "v"})
    return fig


def histogram_figure(values, *, label: str, unit: str):
    """The histogram of ``values`` (display units, the accepted curves) with
    their median (a line) and interquartile range (a band)."""
    go, _ = _plotly()
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    fig = go.Figure(go.Histogram(x=v, nbinsx=40, marker={"color": COLORS[0]}, name="curves"))
    title = f"{label} [{unit}]" if unit else label
    if v.size:
        q1, med, q3 = (float(q) for q in np.percentile(v, [25, 50, 75]))
        fig.add_vrect(x0=q1, x1=q3, fillcolor=COLORS[1], opacity=0.25, line_width=0)
        fig.add_vline(x=med, line={"color": PALETTE["black"], "dash": "dash", "width": 2})
        u = f" {unit}" if unit else ""
        fig.update_layout(title={"text": f"{v.size} accepted curves: median {med:.4g}{u}, "
                                         f"IQR {q1:.4g} to {q3:.4g}{u}",
                                 "font": {"size": 13}})
    fig.update_layout(xaxis={"title": {"text": title}}, yaxis={"title": {"text": "curves"}},
                      bargap=0.05, height=330, margin={"l": 60, "r": 40, "t": 40, "b": 50},
                      showlegend=False, modebar={"orientation": "v"})
    return fig


def curve_figure(*, d_unit: str, f_unit: str, r_unit: str, model: str):
    """The empty curve view: force less baseline against indentation with the
    fitted law and the contact point; the residuals; the force as read with
    its baseline. :func:`curve_traces` gives each curve's data, trace by trace."""
    go, make_subplots = _plotly()
    fig = make_subplots(rows=3, cols=1, vertical_spacing=0.09, row_heights=[0.5, 0.2, 0.3])
    traces = ([(f"{s} (measured)", 1, COLORS[i]) for s, i in SEGMENTS]
              + [("fit", 1, COLORS[3]), ("residual", 2, COLORS[0])]
              + [(f"{s} (as read)", 3, COLORS[i]) for s, i in SEGMENTS]
              + [("baseline", 3, PALETTE["black"])])
    for name, row, color in traces:
        line = name in ("fit", "baseline")
        fig.add_trace(go.Scatter(
            x=[], y=[], name=f"fit: {model}" if name == "fit" else name,
            mode="lines" if line else "markers", legendgroup=str(row),
            line={"color": color, "width": 2.5 if name == "fit" else 1.5},
            marker={"color": color, "size": 3, "opacity": 0.6}), row=row, col=1)
    for row in (1, 3):
        fig.add_vline(x=0, line={"color": PALETTE["black"], "dash": "dash", "width": 1},
                      row=row, col=1)
    # the fit range, moved to each curve's by the page
    fig.add_vrect(x0=0, x1=0, fillcolor=COLORS[3], opacity=0.08, line_width=0, row=1, col=1,
                  name="fit range")
    fig.add_hline(y=0, line={"color": "#999", "width": 1}, row=2, col=1)
    for row, x, y in ((1, "indentation d", f"force less baseline [{f_unit}]"),
                      (2, "indentation d", f"residual [{r_unit}]"),
                      (3, "tip position from the contact point", f"force as read [{f_unit}]")):
        fig.update_xaxes(title_text=f"{x} [{d_unit}]", row=row, col=1)
        fig.update_yaxes(title_text=y, row=row, col=1)
    fig.update_layout(height=620, margin={"l": 70, "r": 40, "t": 20, "b": 50},
                      legend={"orientation": "h", "y": -0.1, "x": 0},
                      modebar={"orientation": "v"})
    return fig


def curve_traces(ident, *, d_f: float, f_f: float, r_f: float) -> list:
    """One curve's data for :func:`curve_figure`, trace by trace, in display
    units (factors ``d_f``, ``f_f``, ``r_f`` from SI): a ``[x, y]`` pair of
    :func:`pack` ed arrays, or None for an empty trace."""
    def pair(x, y, keep=True):
        return [pack(x), pack(y)] if keep else None
    c = ident.curve or {}
    if c:
        idx = _spread(np.size(c["indentation"]), CURVE_POINTS)
        d = np.asarray(c["indentation"], float)[idx] * d_f
        f = np.asarray(c["force"], float)[idx] * f_f
        base = np.asarray(c["baseline"], float)[idx] * f_f
        seg = np.asarray(c["segment"], dtype=object)[idx]
        masks = [seg == name for name, _ in SEGMENTS]
    else:
        d = ident.indentation * d_f
        f, base = ident.force * f_f, np.zeros(ident.force.size)
        masks = [np.ones(d.size, bool), np.zeros(d.size, bool), np.zeros(d.size, bool)]
    out = [pair(d[m], f[m], m.any()) for m in masks]
    if "law_indentation" in c:
        j = _spread(np.size(c["law_indentation"]), _LAW_POINTS)
        out.append(pair(np.asarray(c["law_indentation"])[j] * d_f,
                        np.asarray(c["law_force"])[j] * f_f))
    else:
        j = _spread(ident.indentation.size, _LAW_POINTS)
        out.append(pair(ident.indentation[j] * d_f, ident.fitted[j] * f_f, j.size))
    j = _spread(ident.indentation.size, _RESIDUAL_POINTS)
    out.append(pair(ident.indentation[j] * d_f, ident.residuals[j] * r_f, j.size))
    out += [pair(d[m], f[m] + base[m], m.any()) for m in masks]
    j = _spread(d.size, _LAW_POINTS)  # a baseline is smooth: fewer points draw it
    out.append(pair(d[j], base[j], bool(c)))
    return out
