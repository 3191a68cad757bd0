"""The medium on the command line and in the config (theory 16): --fluid flags,
the [fluid] table, the JSON echo, and the fluid fields of modes/info/noise."""

import dataclasses
import json
import math

import pytest

from piezocantilever import presets
from piezocantilever.beam.fluid import fluid_modes, water
from piezocantilever.cli.main import main
from piezocantilever.config import load_config_text
from piezocantilever.errors import ConfigError


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_modes_json_reports_fluid_frequency_and_q(capsys):
    d = run_json(capsys, "modes", "--preset", "prc400", "--fluid", "water", "--modes", "2",
                 "--json")
    fm = fluid_modes(presets.prc400().with_fluid(water()), 2)
    assert d["modes"][0]["frequency_hz"] == pytest.approx(fm.frequency_hz[0], rel=1e-12)
    assert [m["fluid_frequency_hz"] for m in d["modes"]] == pytest.approx(
        fm.fluid_frequency_hz, rel=1e-12)
    assert [m["quality_factor"] for m in d["modes"]] == pytest.approx(fm.quality_factor,
                                                                     rel=1e-12)
    assert d["config"]["fluid"]["name"] == "water"
    assert d["config"]["fluid"]["density"] == pytest.approx(water().density)


def test_flag_wins_over_file(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('preset = "prc400"\n[fluid]\nname = "air"\ndensity = "1.3 kg/m^3"\n')
    d = run_json(capsys, "modes", str(cfg), "--modes", "1", "--json")
    assert d["config"]["fluid"]["name"] == "air"
    assert d["config"]["fluid"]["density"] == pytest.approx(1.3)
    d = run_json(capsys, "modes", str(cfg), "--modes", "1", "--fluid-density", "2 kg/m^3",
                 "--json")
    assert d["config"]["fluid"]["density"] == pytest.approx(2.0)
    assert d["config"]["fluid"]["name"] == "air"
    d = run_json(capsys, "modes", str(cfg), "--modes", "1", "--fluid", "water", "--json")
    assert d["config"]["fluid"]["density"] == pytest.approx(water().density)


def test_config_fluid_table_and_temperature():
    s = load_config_text('preset = "prc400"\n[noise]\ntemperature = "293.15 K"\n'
                         '[fluid]\nname = "water"\nviscosity = "1.2 mPa s"\n'
                         '[material]\nthermal_conductivity = "130 W/(m K)"\n'
                         '[piezoresistor]\ntcr = "1000 ppm/K"\n')
    assert s.fluid.density == pytest.approx(998.21, abs=0.02)  # water at 20 C
    assert s.fluid.viscosity == pytest.approx(1.2e-3)
    assert s.material.thermal_conductivity == 130.0 and s.piezoresistor.tcr == pytest.approx(1e-3)
    assert load_config_text('preset = "prc400"\n').fluid.is_vacuum


@pytest.mark.parametrize("text, match", [
    ('[fluid]\nname = "honey"\n', "fluid.density"),
    ('[fluid]\nname = "water"\ndensity = "-1 kg/m^3"\n', "density"),
    ('[fluid]\nviscosity = "1 mPa s"\n', "fluid.density"),
    ('[fluid]\nname = "water"\ncolour = "blue"\n', "unknown key fluid.colour"),
])
def test_bad_fluid_tables(text, match):
    with pytest.raises(ConfigError, match=match):
        load_config_text('preset = "prc400"\n' + text)


def test_bad_fluid_flag_exits_2(capsys):
    assert main(["modes", "--preset", "prc400", "--fluid", "honey"]) == 2
    assert "fluid.density" in capsys.readouterr().err


def test_info_and_noise_report_self_heating(capsys):
    info = run_json(capsys, "info", "--preset", "prc400", "--fluid", "air", "--json")
    noise = run_json(capsys, "noise", "--preset", "prc400", "--fluid", "air", "--band",
                     "1:1e3", "--json")
    for d in (info, noise):
        for k in ("max_temperature_rise_k", "mean_resistor_temperature_rise_k",
                  "tip_temperature_rise_k", "thermal_offset_v"):
            assert d[k] > 0
        assert d["max_temperature_rise_k"] > d["tip_temperature_rise_k"]


def test_frf_exact_in_water_crosses_minus_90_at_sader_frequency(capsys):
    fm = fluid_modes(presets.prc400().with_fluid(water()), 1)
    f = float(fm.fluid_frequency_hz[0])
    d = run_json(capsys, "frf", "--preset", "prc400", "--fluid", "water", "--model", "exact",
                 "--output", "tip-deflection", "--freq", str(0.99 * f), str(1.01 * f), "--json")
    lo, hi = d["phase_rad"]
    assert lo > -math.pi / 2 > hi


def test_design_temperature_constraint_and_value():
    from piezocantilever.design.optimize import evaluate_design, parse_constraint
    from piezocantilever.readout.noise import NoiseModel
    from piezocantilever.readout.thermal import self_heating
    c = parse_constraint("temperature<=5K")
    assert (c.quantity, c.op, c.limit) == ("temperature", "<=", 5.0)
    s = presets.prc400().with_fluid(water())
    v = evaluate_design(s, NoiseModel(), band=(1.0, 1e3))
    assert v["temperature"] == self_heating(s).max_rise
    assert v["f1"] == pytest.approx(fluid_modes(s, 1).fluid_frequency_hz[0], rel=1e-12)


@pytest.mark.parametrize("command, extra", [("info", []), ("noise", ["--band", "1:1e3"]),
                                            ("design", ["--band", "1:1e3", "--vary",
                                                        "thickness", "--starts", "1"])])
def test_heat_transfer_coefficient_flag_wins_over_the_file(tmp_path, capsys, command, extra):
    from piezocantilever.readout.thermal import self_heating
    cfg = tmp_path / "c.toml"
    cfg.write_text('preset = "prc400"\n[fluid]\nname = "air"\n'
                   'heat_transfer_coefficient = "500 W/(m^2 K)"\n')
    base = run_json(capsys, command, str(cfg), *extra, "--json")
    assert base["config"]["fluid"]["heat_transfer_coefficient"] == pytest.approx(500.0)
    d = run_json(capsys, command, str(cfg), *extra, "--heat-transfer-coefficient",
                 "0.3 W/(cm^2 K)", "--json")
    assert d["config"]["fluid"]["heat_transfer_coefficient"] == pytest.approx(3000.0)
    assert d["config"]["fluid"]["name"] == "air"
    s = presets.prc400().with_fluid(load_config_text(cfg.read_text()).fluid)
    for d_, h in ((base, 500.0), (d, 3000.0)):
        heat = self_heating(s.with_fluid(dataclasses.replace(s.fluid,
                                                             heat_transfer_coefficient=h)))
        # design reports the rise of its nominal design (and of its optimum)
        got = d_["nominal"]["temperature"] if command == "design" \
            else d_["max_temperature_rise_k"]
        assert got == pytest.approx(heat.max_rise, rel=1e-12)


def test_heat_transfer_coefficient_flag_on_a_named_fluid_and_bad_values(capsys):
    d = run_json(capsys, "info", "--preset", "prc400", "--fluid", "water",
                 "--heat-transfer-coefficient", "1e4", "--json")
    assert d["config"]["fluid"]["heat_transfer_coefficient"] == 1e4
    assert d["config"]["fluid"]["density"] == pytest.approx(water().density)
    for bad, match in (("-1 W/(m^2 K)", "must be >= 0"), ("1 Pa", "expected W/\\(m\\^2 K\\)")):
        assert main(["info", "--preset", "prc400", "--heat-transfer-coefficient", bad]) == 2
        err = capsys.readouterr().err
        assert "--heat-transfer-coefficient" in err and len(err.strip().splitlines()) == 1
        assert __import__("re").search(match, err)


def test_fluid_flag_takes_the_configs_temperature(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('preset = "prc400"\n[noise]\ntemperature = "293.15 K"\n')
    d = run_json(capsys, "modes", str(cfg), "--fluid", "water", "--modes", "1", "--json")
    assert d["config"]["fluid"]["density"] == pytest.approx(water(293.15).density, rel=1e-12)
    assert d["config"]["fluid"]["viscosity"] == pytest.approx(water(293.15).viscosity, rel=1e-12)


def test_fluid_flags_are_not_reported_as_defaults(capsys):
    d = run_json(capsys, "info", "--preset", "prc400", "--json")
    assert "fluid.name" in d["defaulted"] and "fluid.name" in d["config"]["defaulted"]
    d = run_json(capsys, "info", "--preset", "prc400", "--fluid", "water", "--json")
    assert d["medium"] == "water" and d["config"]["fluid"]["name"] == "water"
    assert not [w for w in d["defaulted"] + d["config"]["defaulted"] if w.startswith("fluid.")]
    assert main(["info", "--preset", "prc400", "--fluid", "water"]) == 0
    assert "[fluid]" not in capsys.readouterr().out.splitlines()[-1]
