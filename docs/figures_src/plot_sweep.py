"""
Design sweep (``sweep --plot``)
===============================

The exact static sensitivity over a grid of beam thickness and resistor
end, 40 x 40 designs. Drawn by :func:`~piezocantilever.plotting.sweep.plot_sweep`.
"""

import numpy as np

from piezocantilever import presets
from piezocantilever.design.sweep import sweep
from piezocantilever.plotting import plot_sweep

res = sweep(presets.prc400(), vary={"thickness": np.linspace(2e-6, 5e-6, 40),
                                    "end": np.linspace(50e-6, 200e-6, 40)})
fig = plot_sweep(res, "sensitivity")
