"""The Python API and the command line default every value the same way: each
schema key's default is its dataclass field's, each flag's default the Python
function's, and identical inputs give identical results."""

import argparse
import dataclasses
import inspect
import json

import pytest

from piezocantilever import presets
from piezocantilever.cli.main import build_parser, main
from piezocantilever.config import SCHEMA, load_description
from piezocantilever.config.schema import REQUIRED, UNSET
from piezocantilever.estimation.kalman import KalmanEstimator
from piezocantilever.models import build_model, dpm
from piezocantilever.readout.noise import NoiseModel, ResistorGeometry, resolution


def _subparsers():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def _default(func, name):
    return inspect.signature(func).parameters[name].default


@pytest.mark.parametrize("key", SCHEMA, ids=lambda k: k.where)
def test_each_schema_default_is_its_python_field_s(key):
    if key.field is None:
        return
    cls, name = key.field
    f = {f.name: f for f in dataclasses.fields(cls)}[name]
    if f.default is dataclasses.MISSING:
        assert key.value is REQUIRED
    else:
        assert key.value == (UNSET if f.default is None else f.default)


def test_every_form_flag_defaults_as_dpm_does():
    for name, p in _subparsers().items():
        for a in p._actions:
            if a.dest == "form":
                assert a.default == _default(dpm, "form") == _default(build_model, "form"), name


def test_estimate_force_defaults_are_the_estimator_s():
    p = _subparsers()["estimate-force"]
    modes = next(a for a in p._actions if a.dest == "modes")
    assert modes.default == _default(KalmanEstimator.__init__, "n_modes")


def test_a_preset_reads_the_python_defaults_for_what_it_leaves_out():
    d = load_description(preset="prc400")
    assert d.noise == NoiseModel()


def test_identical_inputs_give_the_same_minimum_detectable_force(tmp_path, capsys):
    """The issue's case: a resistor geometry given in Python with its defaults and on
    the command line with its defaults (legs was 1 in Python, 2 on the command line)."""
    s = presets.prc400()
    geo = ResistorGeometry(width=5e-6, junction_depth=0.3e-6, sheet_resistance=100.0,
                           carrier_concentration=1e25)
    nm = NoiseModel.from_geometry(s, geo, hooge_alpha=1e-5)
    py = resolution(s.with_piezoresistor(resistance=geo.resistance(s.piezoresistor.length)),
                    nm, band=(1.0, 1e4))
    assert main(["noise", "--preset", "prc400", "--band", "1:1e4", "--sheet-resistance", "100",
                 "--resistor-width", "5 um", "--junction-depth", "0.3 um", "--doping",
                 "1e25", "--hooge-alpha", "1e-5", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert cli["mdf_static_n"] == pytest.approx(py.mdf_static, rel=1e-12)
    assert cli["resistance_ohm"] == pytest.approx(geo.resistance(s.piezoresistor.length))
