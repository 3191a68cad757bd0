"""Every result of the physics modules speaks the result protocol (to_dict,
columns, column_units, to_frame, plot), and their docstring examples run."""

import doctest
import importlib
import json
import re

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.beam import mode_set
from piezocantilever.calibration import StaticData, calibrate
from piezocantilever.design.optimize import optimize_design
from piezocantilever.design.sweep import sweep
from piezocantilever.models import modal_coefficients
from piezocantilever.readout import static_sensitivity
from piezocantilever.readout.noise import NoiseModel, bias_tradeoff, noise_budget, resolution
from piezocantilever.results import Result

S = presets.prc400()
KEY = re.compile(r"^[a-z][a-z0-9_]*$")  # io.naming: lower-case snake_case


def _keys(obj):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield k
            yield from _keys(v)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            yield from _keys(v)


def _static_fit():
    f = np.linspace(-50e-9, 50e-9, 21)
    v = static_sensitivity(S.with_cantilever(thickness=3.6e-6)) * f + 1e-4 \
        + np.random.default_rng(1).normal(0, 1e-6, f.size)
    return calibrate(S, static=StaticData(force=f, voltage=v), fit=("thickness",))


RESULTS = {
    "noise_budget": lambda: noise_budget(S, NoiseModel(), np.geomspace(1, 1e5, 50)),
    "resolution": lambda: resolution(S, NoiseModel(), band=(1, 1e4), points=200),
    "bias_tradeoff": lambda: bias_tradeoff(S, NoiseModel(), band=(1, 1e3), biases=[1, 2]),
    "sweep": lambda: sweep(S, vary={"thickness": [3e-6, 4e-6], "end": [60e-6, 90e-6]}),
    "design": lambda: optimize_design(S, NoiseModel(), band=(1, 1e3), vary="bias", starts=1,
                                      points=100),
    "calibration": _static_fit,
    "modes": lambda: mode_set(S, 4),
    "modal_coefficients": lambda: modal_coefficients(S, 6),
}


@pytest.mark.parametrize("name", sorted(RESULTS))
def test_result_protocol(name):
    pd = pytest.importorskip("pandas")
    r = RESULTS[name]()
    assert isinstance(r, Result)
    json.loads(r.to_json())  # strict JSON: no NaN, no numpy types
    bad = [k for k in _keys(r.to_dict()) if not KEY.match(str(k))]
    assert not bad, bad
    cols = r.columns()
    lengths = {len(v) for v in cols.values()}
    assert len(lengths) == 1 and lengths.pop() > 0
    assert set(r.column_units()) <= set(cols)
    frame = r.to_frame()
    from piezocantilever.io.tables import column_name
    assert isinstance(frame, pd.DataFrame) and list(frame.columns) == [
        column_name(k, r.column_units().get(k)) for k in cols]
    fig = r.plot()
    assert fig.axes
    import matplotlib.pyplot as plt
    plt.close(fig)


@pytest.mark.parametrize("module", [
    "piezocantilever.models.piezoresistor", "piezocantilever.readout.noise",
    "piezocantilever.design.sweep", "piezocantilever.config", "piezocantilever.beam.modes",
    "piezocantilever.models.cantilever"])
def test_docstring_examples(module):
    res = doctest.testmod(importlib.import_module(module), verbose=False)
    assert res.attempted > 0 and res.failed == 0


def test_self_heating_keys_carry_their_unit():
    # each arm of the 2 V bridge has 1 V across its 800 ohm: 1.25 mW, four arms 5 mW
    d = resolution(S, NoiseModel(), band=(1, 1e3), points=100).to_dict()
    assert d["power"] == pytest.approx({"per_arm_w": 1.25e-3, "active_w": 1.25e-3,
                                        "bridge_w": 5e-3}, rel=1e-12)


def test_calibration_states_the_units_of_its_nuisance_and_residuals():
    d = _static_fit().to_dict()
    assert d["nuisance"]["voltage_offset"]["unit"] == "V"
    assert d["residual_units"] == {"static": "V"}
