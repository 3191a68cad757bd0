"""Figures checked by what they render: tick labels, axis limits, captions and
legend entries (the defects a reviewer sent back)."""

from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from piezocantilever import presets  # noqa: E402
from piezocantilever.readout.noise import NoiseModel, noise_budget  # noqa: E402


def _texts(fig):
    fig.canvas.draw()
    return fig


def _ticks(axis):
    return [t.get_text() for t in axis.get_ticklabels() if t.get_visible() and t.get_text()]


def _legend(fig):
    out = []
    for ax in fig.axes:
        if ax.get_legend():
            out += [t.get_text() for t in ax.get_legend().get_texts()]
    for leg in fig.legends:
        out += [t.get_text() for t in leg.get_texts()]
    return out


def test_noise_budget_figure_states_band_bias_and_resistance_and_reads_plainly():
    s = presets.prc400()
    b = noise_budget(s, NoiseModel(), np.geomspace(1.0, 1e4, 300))
    fig = _texts(b.plot())
    caption = fig._suptitle.get_text()
    for text in ("1 Hz to 10 kHz", "$V_b$ = 2 V", "R = 800", "300 K"):
        assert text in caption, caption
    force_ticks = _ticks(fig.axes[1].yaxis)
    assert force_ticks and not any("10^" in t or "times" in t for t in force_ticks), force_ticks
    # the voltage panel starts at the lowest curve drawn, not decades under it
    lo = fig.axes[0].get_ylim()[0]
    drawn = min(float(np.min(line.get_ydata())) for line in fig.axes[0].get_lines())
    assert drawn / 2 < lo <= drawn


def test_convergence_figure_ticks_whole_mode_counts_and_states_its_floor():
    from piezocantilever.plotting.models import plot_convergence
    from piezocantilever.studies.convergence import convergence
    fig = _texts(plot_convergence(convergence(presets.prc400(), n_max=8, n_freq=50)))
    for ax in fig.axes[:2]:
        labels = _ticks(ax.xaxis)
        assert labels and all(t.lstrip("\u2212-").isdigit() for t in labels), labels
    assert any("round-off floor" in t for t in _legend(fig))
    assert "1e-16" in fig._suptitle.get_text()


def test_batch_histogram_has_no_offset_and_whole_counts():
    from piezocantilever.plotting.characterization import plot_batch_histogram
    vals = 1.003648706e-10 * (1 + 1e-9 * np.arange(5))
    batch = SimpleNamespace(quantity=lambda: ("stiffness", vals, "N/m"),
                            ok_mask=lambda: np.ones(vals.size, bool), n_curves=vals.size,
                            options=SimpleNamespace(model="spring"))
    fig = _texts(plot_batch_histogram(batch))
    ax = fig.axes[0]
    assert ax.xaxis.get_offset_text().get_text() == ""
    counts = _ticks(ax.yaxis)
    assert counts and all(t.lstrip("\u2212-").isdigit() for t in counts), counts


@pytest.fixture(scope="module")
def loop_run():
    from piezocantilever.control import Spring, simulate_loop
    return simulate_loop(presets.prc400(), sample=Spring(stiffness=5.0),
                         trajectory="ramp:0:200e-9:0.005", duration=0.005, seed=0)


def test_loop_figure_names_every_curve_and_keeps_a_short_caption(loop_run):
    fig = _texts(loop_run.plot())
    caption = fig._suptitle.get_text()
    assert caption.count("\n") <= 2, caption
    entries = _legend(fig)
    assert "true $a$" in entries and "desired $a_d$" in entries
    # the true advance is drawn over (after) the desired one
    labels = [line.get_label() for line in fig.axes[2].get_lines()]
    assert labels.index("true $a$") > labels.index("desired $a_d$")
    # no y label reaches into the panel below it
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    for upper, lower in zip(fig.axes[:3], fig.axes[1:4]):
        label = upper.yaxis.label.get_window_extent(r)
        assert label.y0 >= lower.get_window_extent(r).y1 - 1


def test_compared_runs_caption_has_no_empty_names(loop_run):
    from piezocantilever.plotting.control import plot_loop_comparison
    fig = _texts(plot_loop_comparison({"MRC-PE": loop_run, "again": loop_run}))
    caption = fig._suptitle.get_text()
    assert ";  " not in caption and not caption.split("\n")[1].startswith(" ")
    assert all(part.strip() for part in caption.split("\n")[1].split(";"))


def test_force_indentation_of_simulated_data_is_labelled_so_and_has_no_blank_panel():
    from piezocantilever.characterization import characterize
    from piezocantilever.control import Spring
    r = characterize(presets.prc400(), sample=Spring(stiffness=5.0),
                     protocol="staircase:0:300e-9:3", duration=0.03, seed=0)
    fig = _texts(r.identification.plot())
    entries = _legend(fig)
    assert not any("measured" in e for e in entries), entries
    assert any("simulated" in e for e in entries)
    assert all(ax.get_visible() for ax in fig.axes)
    ident = r.identification
    ident_no_curve = SimpleNamespace(**{**{k: getattr(ident, k) for k in (
        "indentation", "force", "fitted", "residuals", "model", "quality", "source",
        "segment", "values", "uncertainties", "units", "fit_range_m", "truth", "status",
        "ok")}, "curve": None})
    from piezocantilever.plotting.characterization import plot_identification
    fig2 = _texts(plot_identification(ident_no_curve))
    assert len(fig2.axes) == 2 and all(ax.get_visible() for ax in fig2.axes)
