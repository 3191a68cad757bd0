"""Docstring examples run, and result objects expose their data."""

import doctest
import importlib

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.models import dpm


@pytest.mark.parametrize("module", ["piezocantilever.parameters",
                                    "piezocantilever.beam.modes",
                                    "piezocantilever.models.cantilever",
                                    "piezocantilever.models.modal",
                                    "piezocantilever.beam.fluid",
                                    "piezocantilever.io.naming"])
def test_docstring_examples(module):
    res = doctest.testmod(importlib.import_module(module), verbose=False)
    assert res.attempted > 0 and res.failed == 0


def test_result_frame_and_plot():
    pd = pytest.importorskip("pandas")
    m = dpm(presets.prc400(), 2)
    t = np.arange(200) * 1e-7
    r = m.simulate(t, force=np.full(200, 1e-7))
    df = r.to_frame()
    assert isinstance(df, pd.DataFrame)
    # the names the CSV files carry
    assert list(df.columns[:3]) == ["time_s", "voltage_v", "tip_deflection_m"]
    np.testing.assert_array_equal(df["voltage_v"].to_numpy(), r["voltage"])
    fig = r.plot()
    assert len(fig.axes) == 3
