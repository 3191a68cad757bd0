"""Figures. The core never imports this package; it imports the core. Every
function takes computed results and returns a matplotlib Figure, computing
nothing of its own; one module per stage of the pipeline, the shared
conventions in :mod:`piezocantilever.plotting._base`.
"""

from ._base import (COLORS, PALETTE, REFERENCE, SIGNALS, axis_label, describe_model,
                    figure_suffixes, format_value, legend_outside, pyplot, save_figure,
                    series_style, set_caption, si_scale, signal_label, subplots, time_scale)
from .control import loop_caption, plot_characterization, plot_loop, plot_loop_comparison
from .calibration import plot_calibration
from .export import plot_replay, plot_test_record
from .estimation import plot_estimation_errors, plot_estimator_comparison, plot_force_estimate
from .models import plot_bode, plot_convergence, plot_fig6, plot_simulation
from .noise import plot_bias_tradeoff, plot_mdf_bandwidth, plot_noise_budget, plot_resolution
from .sweep import plot_sweep

__all__ = ["COLORS", "PALETTE", "REFERENCE", "SIGNALS", "axis_label", "describe_model",
           "figure_suffixes", "format_value", "legend_outside", "loop_caption",
           "plot_bias_tradeoff", "plot_bode", "plot_calibration", "plot_characterization",
           "plot_convergence", "plot_estimation_errors", "plot_estimator_comparison",
           "plot_fig6", "plot_force_estimate", "plot_loop", "plot_loop_comparison",
           "plot_mdf_bandwidth", "plot_noise_budget", "plot_replay", "plot_resolution",
           "plot_simulation", "plot_test_record",
           "plot_sweep", "pyplot", "save_figure", "series_style", "set_caption",
           "si_scale", "signal_label", "subplots", "time_scale"]
