"""The figures follow the conventions of docs/conventions.md, checked on the
Figure objects the plotting functions return: every axis label names a unit
in brackets and no variable name, legends lie inside the figure and outside
the data, the caption states the model, and each figure shows what its
issue asked for (the true force, an error panel, distinct styles, ...)."""

from __future__ import annotations

import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from piezocantilever import presets  # noqa: E402
from piezocantilever import plotting  # noqa: E402
from piezocantilever.errors import OutputError  # noqa: E402

UNIT = re.compile(r"\[[^\]]+\]\s*$")
MATH = re.compile(r"\$[^$]*\$")
VARIABLE = re.compile(r"\b[A-Za-z]+_[A-Za-z_]+\b")  # tip_deflection, volts_per_newton, V_o


@pytest.fixture(scope="module")
def sensor():
    return presets.prc400()


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def labels(fig):
    out = []
    for ax in fig.axes:
        for text in (ax.get_xlabel(), ax.get_ylabel()):
            if text:
                out.append(text)
    return out


def check_conventions(fig, *, model: str | None = None):
    """The checks every figure passes."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    found = labels(fig)
    assert found, "no axis labels"
    for text in found:
        flat = " ".join(text.split())
        assert UNIT.search(flat), f"label without a unit in brackets: {text!r}"
        plain = MATH.sub("", flat)
        assert not VARIABLE.search(plain), f"variable name as a label: {text!r}"
    box = fig.bbox
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    for leg in legends:
        ext = leg.get_window_extent(renderer)
        assert ext.x0 >= box.x0 - 1 and ext.y0 >= box.y0 - 1, "legend leaves the figure"
        assert ext.x1 <= box.x1 + 1 and ext.y1 <= box.y1 + 1, "legend leaves the figure"
        for ax in fig.axes:
            assert not ext.overlaps(ax.get_window_extent(renderer)), "legend over the data"
    title = fig._suptitle
    assert title is not None and title.get_text(), "no caption"
    ext = title.get_window_extent(renderer)
    assert ext.x0 >= box.x0 - 1 and ext.x1 <= box.x1 + 1, "caption wider than the figure"
    if model is not None:
        assert model in title.get_text(), (model, title.get_text())
    return title.get_text()


def line_labels(ax):
    return [ln.get_label() for ln in ax.get_lines()]


# -- the shared helpers ------------------------------------------------------------
@pytest.mark.parametrize("values, unit, expected", [
    ([0.0, 2.5e-9], "m", (1e9, "nm")),
    ([120e-6], "V", (1e6, "\u00b5V")),
    ([0.5e-12], "kg", (1e15, "pg")),
    ([3e4], "Hz", (1e-3, "kHz")),
    ([1183.1], "V/N", (1.0, "V/N")),
    ([2e-4], "N s/m", (1e6, "\u00b5N s/m")),
    ([4e-9], "V/sqrt(Hz)", (1e9, "nV/\u221aHz")),
    ([np.nan, 0.0], "N", (1.0, "N")),
])
def test_si_scale(values, unit, expected):
    factor, shown = plotting.si_scale(values, unit)
    assert factor == pytest.approx(expected[0])
    assert shown == expected[1]


def test_log_axes_take_the_prefix_from_the_middle_of_the_range():
    assert plotting.si_scale([1e3, 1e6], "Hz", log=True)[1] == "kHz"
    assert plotting.si_scale([1e3, 1e6], "Hz")[1] == "MHz"


@pytest.mark.parametrize("t, unit", [([0, 2e-3], "ms"), ([0, 3e-4], "\u00b5s"),
                                     ([0, 0.1], "ms"), ([0, 5.0], "s")])
def test_one_time_unit_from_the_record_length(t, unit):
    assert plotting.time_scale(t)[1] == unit


def test_values_carry_units_and_uncertainty():
    assert plotting.format_value(5.003, "N/m", uncertainty=0.0016) == "5.0030 \u00b1 0.0016 N/m"
    assert plotting.format_value(2.0003e-6, "m", uncertainty=6.7e-10).endswith("\u00b5m")


def test_model_descriptions():
    assert plotting.describe_model("DPM-4") == "DPM-4, classical form"
    assert plotting.describe_model("DPM-8-sc") == "DPM-8, static-correction form"
    assert plotting.describe_model("DPM-4 static-correction") == "DPM-4, static-correction form"
    assert plotting.describe_model("DPM-8 (static corr.)") == "DPM-8, static-correction form"
    assert plotting.describe_model("DPM-3 (classical)") == "DPM-3, classical form"
    assert "loss factor" in plotting.describe_model("exact", loss_factor=0.00625)


def test_palette_is_okabe_ito_and_series_differ():
    assert plotting.COLORS[0] == "#0072B2" and "#000000" not in plotting.COLORS
    styles = {(s["color"], str(s["ls"]), s["marker"])
              for s in (plotting.series_style(i, markers=True) for i in range(6))}
    assert len(styles) == 6


def test_caption_wraps_to_the_figure_and_keeps_math_whole():
    fig, _ = plotting.subplots(figsize=(4, 3))
    plotting.set_caption(fig, "title", model="a long model line, $k_s = 5$ N/m, " * 4)
    text = fig._suptitle.get_text()
    assert text.count("\n") >= 2
    assert all(line.count("$") % 2 == 0 for line in text.splitlines())


@pytest.mark.parametrize("suffix", [".png", ".pdf", ".svg"])
def test_save_figure_picks_the_format_from_the_suffix(tmp_path, suffix):
    fig, ax = plotting.subplots()
    ax.plot([0, 1])
    path = tmp_path / f"f{suffix}"
    plotting.save_figure(fig, path)
    head = path.read_bytes()[:8]
    assert {".png": b"\x89PNG", ".pdf": b"%PDF", ".svg": b"<?xml"}[suffix] in head


@pytest.mark.parametrize("name", ["f.xyz", "f"])
def test_save_figure_refuses_a_format_the_canvas_cannot_write(tmp_path, name):
    fig, _ = plotting.subplots()
    with pytest.raises(OutputError, match="suffix"):
        plotting.save_figure(fig, tmp_path / name)
    assert not (tmp_path / name).exists()
    assert ".png" in plotting.figure_suffixes()


# -- each figure -------------------------------------------------------------------
def test_simulation_figure(sensor):
    from piezocantilever.models import dpm
    t = np.arange(2000) * 1e-6  # 2 ms
    res = dpm(sensor, 2).simulate(t, force=np.full(t.size, 100e-9))
    fig = res.plot()
    check_conventions(fig, model="DPM-2, static-correction form")  # the default form
    assert len(fig.axes) == 3
    assert "[ms]" in fig.axes[-1].get_xlabel()
    text = " ".join(labels(fig))
    assert "tip deflection $w_L$" in text and "bridge output $V_o$" in text
    short = dpm(sensor, 2).simulate(t[:300], force=np.full(300, 100e-9)).plot()
    assert "[\u00b5s]" in short.axes[-1].get_xlabel()


def _estimate(true_force):
    from piezocantilever.estimation import EstimationResult
    t = np.arange(500) * 1e-6
    f_hat = true_force + 1e-9 * np.sin(t * 1e4)
    return t, EstimationResult(t=t, force=f_hat, force_std=np.full(t.size, 2e-9),
                               method="kalman", metadata={"model": "DPM-4 static-correction"})


def test_force_estimate_overlays_the_true_force_with_an_error_panel():
    t = np.arange(500) * 1e-6
    f = np.where(t > 1e-4, 100e-9, 0.0)
    _, est = _estimate(f)
    fig = plotting.plot_force_estimate(est, voltage=f * 1183.0, true_force=f)
    check_conventions(fig, model="DPM-4, static-correction form")
    assert len(fig.axes) == 3
    force_ax = next(ax for ax in fig.axes if "tip force" in ax.get_ylabel())
    true = [ln for ln in force_ax.get_lines() if ln.get_label() == "true $f$"]
    assert true and np.allclose(true[0].get_ydata(), f * 1e9)
    assert any("estimation error" in ax.get_ylabel() for ax in fig.axes)
    assert "[\u00b5s]" in fig.axes[-1].get_xlabel()  # 0.5 ms record


def test_force_estimate_without_the_truth_has_no_error_panel():
    _, est = _estimate(np.zeros(500))
    fig = plotting.plot_force_estimate(est)
    check_conventions(fig)
    assert len(fig.axes) == 1
    assert "true $f$" not in line_labels(fig.axes[0])


def test_force_estimate_refuses_misaligned_arrays():
    from piezocantilever.errors import ParameterError
    _, est = _estimate(np.zeros(500))
    with pytest.raises(ParameterError, match="true_force"):
        plotting.plot_force_estimate(est, true_force=np.zeros(10))


@pytest.fixture(scope="module")
def loop(sensor):
    from piezocantilever.control import Spring, simulate_loop
    return simulate_loop(sensor, sample=Spring(5.0), trajectory="ramp:0:100e-9:0.004",
                         duration=0.008, controller="mrcpe", estimator="kalman")


def test_loop_figure_has_an_error_panel_and_defines_the_advance(loop):
    fig = loop.plot()
    caption = check_conventions(fig, model="MRC-PE")
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    err = next(ax for ax in fig.axes if "force error" in ax.get_ylabel())
    assert any("tracking" in lb for lb in line_labels(err))
    assert any("a - z_s(0)" in lb for lb in ylabels)
    assert "stage advance" in caption and "surface position" in caption
    assert not any("advance - z_s0" in lb for lb in ylabels)


def test_loop_comparison_figure(loop):
    fig = plotting.plot_loop_comparison({"MRC-PE": loop, "again": loop}, title="ramp")
    check_conventions(fig)
    assert any("tracking error" in ax.get_ylabel() for ax in fig.axes)


def test_characterization_figure_gives_values_with_units():
    from types import SimpleNamespace
    d = np.linspace(0, 50e-9, 200)
    f = 5.0 * d
    # the attributes the figure reads, as an identification carries them
    ident = SimpleNamespace(model="spring", values={"stiffness": 5.003, "contact_point": 2e-6,
                                                    "baseline_offset": 1e-10},
                            uncertainties={"stiffness": 0.0016, "contact_point": 6.7e-10},
                            units={"stiffness": "N/m", "contact_point": "m",
                                   "baseline_offset": "N"},
                            indentation=d, force=f, fitted=f, residuals=np.zeros_like(d))
    fig = plotting.plot_characterization(ident)
    caption = check_conventions(fig, model="spring sample")
    assert "5.0030 \u00b1 0.0016 N/m" in caption and "b_0" not in caption
    assert "indentation $d$ [nm]" in fig.axes[-1].get_xlabel()


def test_fig6_separates_the_models_near_the_exact_line(sensor):
    from piezocantilever.studies.fig6 import fig6
    fig = plotting.plot_fig6(fig6(sensor, n_force=5, n_points=4))
    check_conventions(fig, model="classical form")
    assert len(fig.axes) == 4
    residual = fig.axes[1]
    assert "minus exact" in residual.get_ylabel()
    styles = [(ln.get_color(), ln.get_linestyle(), ln.get_marker())
              for ln in residual.get_lines() if ln.get_linestyle() != "None"]
    assert len(styles) >= 3 and len(set(styles)) == len(styles)
    # the full record is an envelope: about two points per ringing period, not every sample
    envelope = fig.axes[3].get_lines()[0]
    assert len(envelope.get_xdata()) < 2000


def test_bode_states_the_hysteretic_damping_of_the_exact_model(sensor):
    from piezocantilever.studies.bode import bode
    fig = plotting.plot_bode(bode(sensor, n_freq=40), loss_factor=0.00625)
    caption = check_conventions(fig)
    assert "hysteretic" in caption and "0.00625" in caption
    assert "[kHz]" in fig.axes[-1].get_xlabel()


def test_convergence_figure(sensor):
    from piezocantilever.studies.convergence import convergence
    fig = plotting.plot_convergence(convergence(sensor, n_max=3, n_freq=10))
    check_conventions(fig, model="exact PDE")


def test_sweep_colour_bar_names_the_quantity(sensor):
    from piezocantilever.design.sweep import sweep
    res = sweep(sensor, vary={"thickness": np.linspace(2e-6, 5e-6, 4),
                              "end": np.linspace(50e-6, 200e-6, 3)})
    fig = plotting.plot_sweep(res, "sensitivity")
    check_conventions(fig, model="exact")
    text = " ".join(labels(fig))
    assert "static sensitivity" in text and "[V/N]" in text
    assert "mV/uN" not in text  # the quantity in SI, named in words (no variable names)
    line = plotting.plot_sweep(sweep(sensor, vary={"thickness": np.linspace(2e-6, 5e-6, 4)}),
                               "f1_hz")
    check_conventions(line)
    assert "[kHz]" in line.axes[0].get_ylabel()


def test_bias_tradeoff_legend_is_outside_the_frame():
    vb = np.geomspace(0.25, 10, 6)
    from piezocantilever.readout.noise import BiasTradeoff
    tr = BiasTradeoff(band=(1.0, 10e3), bias=vb, power_per_arm=vb ** 2 / 3200,
                      mdf_dynamic=1e-9 / vb, mdf_static=1.1e-9 / vb)
    fig = plotting.plot_bias_tradeoff(tr, band=(1.0, 10e3))
    check_conventions(fig)
    assert fig.legends and len(fig.legends[0].get_texts()) == 3


def test_docstring_examples_of_the_conventions():
    import doctest

    from piezocantilever.plotting import _labels
    res = doctest.testmod(_labels, verbose=False)
    assert res.attempted > 0 and res.failed == 0


# -- the noise figures ---------------------------------------------------------------
@pytest.fixture(scope="module")
def readout(sensor):
    from piezocantilever.readout.noise import with_resistor_geometry
    from piezocantilever.studies.noise import REPRESENTATIVE_GEOMETRY, representative_noise
    s = with_resistor_geometry(sensor, REPRESENTATIVE_GEOMETRY)
    return s, representative_noise(s)


def test_noise_budget_figure(readout):
    from piezocantilever.readout.noise import noise_budget
    s, nm = readout
    fig = noise_budget(s, nm, np.geomspace(1.0, 1e5, 300)).plot()
    caption = check_conventions(fig, model="DPM-6, static-correction form")
    assert "300 K" in caption
    top, bottom = fig.axes[:2]
    assert "[nV/\u221aHz]" in top.get_ylabel() and "[pN/\u221aHz]" in bottom.get_ylabel()
    assert "[Hz]" in bottom.get_xlabel()  # the prefix of the middle of 1 Hz..100 kHz
    lines = {ln.get_label(): ln for ln in top.get_lines()}
    assert {"Johnson", "Hooge 1/f", "amplifier", "thermomechanical", "base sensor",
            "total"} <= set(lines)
    assert lines["total"].get_color() == plotting.PALETTE["black"]
    assert all(lines[k].get_color() in plotting.COLORS for k in lines if k != "total")


def test_resolution_figure_states_the_band_and_the_forces(readout):
    from piezocantilever.readout.noise import resolution
    s, nm = readout
    r = resolution(s, nm, band=(1.0, 10e3), points=300)
    caption = check_conventions(r.plot(), model="DPM-6, static-correction form")
    assert "1 Hz to 10 kHz" in caption
    assert plotting.format_value(r.mdf_dynamic, "N") in caption


def test_mdf_against_bandwidth_keeps_coinciding_curves_apart():
    f = np.geomspace(10.0, 1e5, 8)
    fig = plotting.plot_mdf_bandwidth(f, {"DPM": 1e-10 * np.sqrt(f),
                                          "static": 1e-10 * np.sqrt(f),
                                          "lumped": 0.8e-10 * np.sqrt(f)}, n_modes=6)
    check_conventions(fig, model="DPM-6, static-correction form")
    ax = fig.axes[0]
    assert "[kHz]" in ax.get_xlabel() and "[nN]" in ax.get_ylabel()
    styles = {(ln.get_color(), ln.get_linestyle(), ln.get_marker()) for ln in ax.get_lines()}
    assert len(styles) == 3


@pytest.mark.slow
def test_the_noise_study_draws_through_the_plotting_functions(tmp_path, monkeypatch):
    from piezocantilever.studies import noise as study
    drawn = []
    real = plotting.save_figure

    def keep(fig, path, **kw):
        drawn.append((path.name, check_conventions(fig)))
        real(fig, path, **kw)

    monkeypatch.setattr(plotting, "save_figure", keep)
    study.run(tmp_path, quick=True, progress=lambda m: None)
    names = [n for n, _ in drawn]
    assert names == ["noise_psd.png", "mdf_vs_bandwidth.png", "bias_tradeoff.png"]
    assert all("static-correction form" in c or "DPM" in c for _, c in drawn)


# -- Bode, calibration and estimation ----------------------------------------------------------
def test_bode_result_carries_the_loss_factor_of_its_exact_curve(sensor):
    from piezocantilever.studies.bode import bode
    # the preset's Q = 160: the exact curve's hysteretic loss factor is 1/Q_1
    res = bode(sensor, n_freq=40)
    assert res.loss_factor == pytest.approx(1 / 160, rel=1e-12)
    caption = check_conventions(plotting.plot_bode(res))
    assert "loss factor \u03b7 = 0.00625" in caption


@pytest.fixture(scope="module")
def frf_fit(sensor):
    from piezocantilever.calibration import FRFData, calibrate
    from piezocantilever.models.cantilever import modal_coefficients
    rng = np.random.default_rng(5)
    true = sensor.with_cantilever(thickness=3.4e-6).with_damping(140.0)
    f = np.geomspace(20e3, 40e3, 60)
    out = {}
    for kind, output in (("base-voltage", "voltage"), ("base-tip", "tip-deflection")):
        g = modal_coefficients(true, 6).transfer(f, input="base-acceleration", output=output)
        g = g * np.exp(rng.normal(0, 0.01, f.size) + 1j * rng.normal(0, 0.01, f.size))
        out[kind] = calibrate(sensor, frf=FRFData(freq=f, response=g, kind=kind),
                              fit="thickness,q1")
    return out


@pytest.mark.parametrize("kind, unit, symbol", [
    ("base-voltage", "[V s\u00b2/m]", r"V_o / \ddot S"),
    ("base-tip", "[s\u00b2]", r"w_L / \ddot S")])
def test_calibration_figure_has_units_a_phase_panel_and_the_fitted_values(frf_fit, kind, unit,
                                                                         symbol):
    r = frf_fit[kind]
    fig = r.plot()
    caption = check_conventions(fig, model=f"DPM-{r.n_modes}, static-correction form")
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    magnitude = next(lb for lb in ylabels if "response per base acceleration" in lb)
    assert magnitude.endswith(unit) and f"|{symbol}|" in magnitude
    phase = next(ax for ax in fig.axes if ax.get_ylabel().startswith("phase"))
    assert phase.get_ylabel().endswith("[\u00b0]")
    assert {"FRF data", "fitted model"} <= set(line_labels(phase))
    h = r.parameter("thickness")
    assert plotting.format_value(h.value, "m", uncertainty=h.std) in caption
    assert "quality factor $Q_1$ = " in caption and "thickness $h$" in caption
    assert "q1" not in caption


def test_calibration_figure_of_static_and_thermal_data(sensor):
    from piezocantilever.calibration import StaticData, ThermalData, calibrate
    from piezocantilever.readout.noise import thermomechanical_psd
    rng = np.random.default_rng(2)
    force = np.linspace(0, 200e-9, 15)
    volts = 1183.1 * force + 1e-4 + rng.normal(0, 1e-6, force.size)
    f = np.geomspace(1e3, 1e5, 200)
    psd = (thermomechanical_psd(sensor, f) + 1.3e-17) * rng.gamma(50, 1 / 50, f.size)
    r = calibrate(sensor, static=StaticData(force=force, voltage=volts),
                  thermal=ThermalData(freq=f, psd=psd, averages=50), fit="offset,q1")
    fig = r.plot()
    caption = check_conventions(fig)
    assert "300 K" in caption and "bridge offset" in caption
    text = " ".join(labels(fig))
    assert "reference force $f$ [nN]" in text and "bridge output $V_o$ [\u00b5V]" in text
    assert "[nV/\u221aHz]" in text


def test_estimate_force_plot_overlays_the_true_force(tmp_path, capsys, monkeypatch):
    from piezocantilever.cli import common
    from piezocantilever.cli.main import main
    run = tmp_path / "run.csv"
    assert main(["simulate", "--preset", "prc400", "--modes", "3", "--force",
                 "step:1e-7:2e-4", "--duration", "1e-3", "--rate", "2e6", "--out",
                 str(run)]) == 0
    figs = []
    monkeypatch.setattr(common, "save_plot", lambda tx, target, fig: figs.append(fig))
    assert main(["estimate-force", "--preset", "prc400", "--data", str(run), "--modes", "3",
                 "--plot", str(tmp_path / "f.png")]) == 0
    fig, = figs
    check_conventions(fig, model="static-correction form")
    force_ax = next(ax for ax in fig.axes if "tip force" in ax.get_ylabel())
    true = [ln for ln in force_ax.get_lines() if ln.get_label() == "true $f$"]
    assert true and np.nanmax(true[0].get_ydata()) == pytest.approx(100.0)  # nN
    assert any("estimation error" in ax.get_ylabel() for ax in fig.axes)
    assert any("bridge output" in ax.get_ylabel() for ax in fig.axes)


def test_estimator_comparison_and_error_figures():
    t = np.arange(400) * 1e-6
    forces = {"step": np.where(t > 1e-4, 1e-7, 0.0), "sine": 1e-7 * np.sin(2e4 * t)}
    est = {k: {"kalman": f + 1e-9, "inverse": f - 2e-9} for k, f in forces.items()}
    fig = plotting.plot_estimator_comparison(t, forces, est, truth="DPM-12-sc",
                                             estimator_model="DPM-4-sc")
    check_conventions(fig, model="estimators on the DPM-4, static-correction form")
    force_axes = [ax for ax in fig.axes if "tip force" in ax.get_ylabel()]
    assert len(force_axes) == 2
    assert all("true force" in line_labels(ax) for ax in force_axes)
    assert sum("error" in ax.get_ylabel() for ax in fig.axes) == 2
    assert "[\u00b5s]" in fig.axes[-1].get_xlabel()
    bars = plotting.plot_estimation_errors({k: {"kalman": 1e-9, "inverse": 2e-9}
                                            for k in forces})
    check_conventions(bars)
    assert "[nN]" in bars.axes[0].get_ylabel()


def test_identification_and_batch_figures_follow_the_conventions():
    from piezocantilever.characterization import (BatchResult, Curve, FitOptions,
                                                  identify_curve)
    from piezocantilever.plotting.characterization import (plot_batch_histogram,
                                                           plot_identification)
    # a synthetic Hertz curve (E* = 2 kPa, R = 5 um), approach and retract
    a = np.concatenate([np.linspace(0, 4e-6, 800), np.linspace(4e-6, 0, 800)])
    x0, k = 2.4e-6, 0.02
    d = np.zeros_like(a)
    for _ in range(60):  # d + F(d) / k = a - x0, by fixed-point on the compliance
        d = np.maximum(a - x0 - 4 / 3 * 2e3 * np.sqrt(5e-6) * d ** 1.5 / k, 0)
    f = 4 / 3 * 2e3 * np.sqrt(5e-6) * d ** 1.5 + np.random.default_rng(0).normal(0, 2e-11,
                                                                                 a.size)
    opts = FitOptions(model="hertz", tip_radius=5e-6, poisson=0.5)
    r = identify_curve(Curve(source="synthetic curve", force=f, advance=a, stiffness=k), opts)
    assert r.ok
    caption = check_conventions(plot_identification(r), model="fitted (1 sigma)")
    assert "synthetic curve" in caption and "Hertz" in caption and "kPa" in caption
    check_conventions(plot_batch_histogram(BatchResult(curves=[r, r], options=opts)),
                      model="Hertz")
