"""The report's map layout and its packing of curves, without a browser."""

from __future__ import annotations

import base64

import numpy as np
import pytest

pytest.importorskip("plotly")

from piezocantilever.plotting.report_figures import map_layout, pack  # noqa: E402


def test_a_grid_of_positions_is_a_heat_map_grid():
    x, y = np.meshgrid(np.arange(5) * 2e-6, np.arange(3) * 2e-6 + 1e-3)
    lay = map_layout(x.ravel(), y.ravel())
    assert lay.grid is not None and lay.unit == "mm"
    assert lay.dx == pytest.approx(2e-3) and lay.dy == pytest.approx(2e-3)
    assert len(lay.grid[0]) == 5 and len(lay.grid[1]) == 3


def test_a_grid_with_a_missing_curve_keeps_its_pitch():
    x, y = np.meshgrid(np.arange(4) * 1e-6, np.arange(4) * 1e-6)
    keep = np.ones(16, bool)
    keep[5] = False
    lay = map_layout(x.ravel()[keep], y.ravel()[keep])
    assert lay.grid is not None and len(lay.grid[0]) == 4 and len(lay.grid[1]) == 4


def test_scattered_positions_are_markers_and_no_positions_a_file_order_layout():
    rng = np.random.default_rng(0)
    lay = map_layout(rng.uniform(0, 1e-5, 20), rng.uniform(0, 1e-5, 20))
    assert lay.grid is None and lay.dx is None
    none = map_layout(np.full(10, np.nan), np.full(10, np.nan))
    assert none.grid is not None and none.unit == "" and "file order" in none.note
    assert sorted(zip(none.x, none.y)) == sorted({(i % 4, i // 4) for i in range(10)})


def test_every_curve_has_a_cell_even_at_a_shared_position():
    x = np.array([0.0, 1e-6, 1e-6, 1e-6, np.nan])
    y = np.array([0.0, 0.0, 0.0, 0.0, np.nan])
    cells = map_layout(x, y).cells(["a", "b", "c", "d", "e"])
    assert sorted(c[0] for c in cells) == ["a", "b", "c", "d"]  # "e" has no position
    shared = sorted((c[3], c[4]) for c in cells if c[0] != "a")
    assert shared == [(0, 3), (1, 3), (2, 3)]


def test_scattered_cells_know_their_nearest_neighbour():
    x = np.array([0.0, 3e-6, 3e-6 + 4e-6 * 0.6, 20e-6])
    y = np.array([0.0, 4e-6, 4e-6 + 4e-6 * 0.8, 0.0])
    cells = {c[0]: c[5] for c in map_layout(x, y).cells(list("abcd"))}
    # display unit um: |ab| = 5, |bc| = 4, |cd| = hypot(20 - 5.4, 7.2)
    assert cells["a"] == pytest.approx(5.0) and cells["b"] == pytest.approx(4.0)
    assert cells["c"] == pytest.approx(4.0)
    assert cells["d"] == pytest.approx(np.hypot(20 - 5.4, 7.2))


def test_packed_values_decode_within_half_a_step():
    a = np.array([1.5e-9, -2.0e-9, np.nan, 3.25e-9, 0.0])
    lo, step, text = pack(a)
    n = np.frombuffer(base64.b64decode(text), dtype="<u2")
    back = np.where(n == 65535, np.nan, lo + step * n)
    np.testing.assert_allclose(back[[0, 1, 3, 4]], a[[0, 1, 3, 4]], atol=step / 2 + 1e-30)
    assert np.isnan(back[2]) and step == pytest.approx((3.25e-9 + 2.0e-9) / 65534)
    assert pack([]) is None
