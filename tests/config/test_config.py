"""TOML configuration: units, presets, overrides, and every rule's error."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from piezocantilever import ParameterError, Sensor, presets
from piezocantilever.config import (NOISE_KEYS, ConfigError, load_config, load_config_text,
                                    sensor_to_dict, write_config)
from piezocantilever.errors import UnitError
from piezocantilever.units import parse_quantity

FULL = """
[cantilever]
length = "400 um"
width = "50 um"
thickness = "3.5 um"
tip_mass = "0 kg"
[material]
youngs_modulus = "169 GPa"
density = "2330 kg/m^3"
poisson_ratio = 0.064
[piezoresistor]
start = "0 um"
end = "133.33 um"
pi_longitudinal = "71.8e-11 1/Pa"
pi_transverse = "-66.3e-11 1/Pa"
[bridge]
bias = "2 V"
active_arms = 1
gain = 1.0
[damping]
quality_factor = 160
"""


def test_full_file_equals_preset():
    s = load_config_text(FULL)
    p = presets.prc400()
    assert s.cantilever == p.cantilever and s.material == p.material
    assert s.offset == pytest.approx(p.offset)
    assert s.piezoresistor.resistance == 800.0  # optional default


def test_preset_with_override():
    s = load_config_text('preset = "prc400"\n[cantilever]\nthickness = "2 um"\n'
                         '[damping]\nquality_factor = [100, 200, 300]')
    assert s.cantilever.thickness == pytest.approx(2e-6)
    assert s.cantilever.length == pytest.approx(400e-6)
    assert s.damping.zeta(4) == pytest.approx([1 / 200, 1 / 400, 1 / 600, 1 / 600])


def test_si_numbers_and_other_units():
    s = load_config_text('preset = "prc400"\n[cantilever]\nlength = 0.0005\n'
                         'width = "0.05 mm"\ntip_mass = "1 ng"\n[bridge]\nbias = "1500 mV"')
    assert s.cantilever.length == 5e-4
    assert s.cantilever.width == pytest.approx(5e-5)
    assert s.cantilever.tip_mass == pytest.approx(1e-12)
    assert s.bridge.bias == pytest.approx(1.5)


def test_round_trip_through_file(tmp_path):
    s = presets.prc400().with_cantilever(tip_mass=3e-11).with_damping((120.0, 90.0))
    path = write_config(s, tmp_path / "c.toml", header="fitted")
    back = load_config(path)
    assert back == s
    assert sensor_to_dict(back) == sensor_to_dict(s)


@pytest.mark.parametrize("text, match", [
    ('preset = "prc400"\n[cantilever]\nlength = "400 Pa"', "dimension"),
    ('preset = "prc400"\n[cantilever]\nlenght = "400 um"', "unknown key cantilever.lenght"),
    ('preset = "prc400"\n[beam]\nlength = "400 um"', "unknown table"),
    ('preset = "prc999"', "preset"),
    ('[cantilever]\nlength = "400 um"', "missing key"),
    ('preset = "prc400"\n[cantilever]\nlength = "-400 um"', "positive"),
    ('preset = "prc400"\n[cantilever]\nlength = "nan um"', "finite|positive|not a number"),
    ('preset = "prc400"\n[cantilever]\ntip_mass = "-1 ng"', "negative"),
    ('preset = "prc400"\n[material]\npoisson_ratio = 0.5', r"\(-1, 0.5\)"),
    ('preset = "prc400"\n[material]\npoisson_ratio = -1.0', r"\(-1, 0.5\)"),
    ('preset = "prc400"\n[piezoresistor]\nend = "450 um"', "beyond the beam length"),
    ('preset = "prc400"\n[piezoresistor]\nstart = "200 um"', "before its end"),
    ('preset = "prc400"\n[piezoresistor]\nstress_state = "wide"', "narrow"),
    ('preset = "prc400"\n[bridge]\nactive_arms = 3', "1, 2 or 4"),
    ('preset = "prc400"\n[damping]\nquality_factor = 0', "positive"),
    ('preset = "prc400"\n[cantilever]\nlength = "400 blargs"', "unknown unit"),
    ('preset = "prc400"\n[cantilever]\nlength = "400"', "no unit"),
    ('preset = "prc400"\n[cantilever\n', "not valid TOML"),
])
def test_bad_configs_are_named(text, match):
    with pytest.raises(ConfigError, match=match):
        load_config_text(text)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.toml")


def test_error_names_value_and_rule():
    with pytest.raises(ParameterError) as err:
        load_config_text('preset = "prc400"\n[piezoresistor]\nend = "450 um"')
    msg = str(err.value)
    assert "450 um" in msg and "400 um" in msg


@given(value=st.floats(1e-9, 1e3, allow_nan=False), unit=st.sampled_from(
    [("m", 1.0), ("mm", 1e-3), ("um", 1e-6), ("nm", 1e-9)]))
@settings(max_examples=50, deadline=None)
def test_length_parsing_scales(value, unit):
    name, scale = unit
    got = parse_quantity(f"{value!r} {name}", "m", where="x")
    assert math.isclose(got, value * scale, rel_tol=1e-12)


@given(text=st.text(max_size=20))
@settings(max_examples=100, deadline=None)
def test_parser_never_crashes_unexpectedly(text):
    try:
        v = parse_quantity(text, "m", where="x")
    except UnitError:
        return
    assert math.isfinite(v)


@given(L=st.floats(1e-6, 1e-2), frac=st.floats(0.01, 1.0), h=st.floats(1e-8, 1e-4))
@settings(max_examples=50, deadline=None)
def test_valid_sensors_construct(L, frac, h):
    import dataclasses
    p = presets.prc400()
    s = Sensor(cantilever=dataclasses.replace(p.cantilever, length=L, thickness=h),
               material=p.material,
               piezoresistor=dataclasses.replace(p.piezoresistor, end=L * frac, offset=None))
    assert isinstance(s, Sensor) and s.stiffness > 0


def test_written_values_read_as_written(tmp_path):
    # a value the parser gave exactly (400 um -> 0.0004) is written as its shortest text
    path = write_config(presets.prc400(), tmp_path / "c.toml")
    text = path.read_text()
    assert "length = 0.0004\n" in text and "thickness = 3.5e-06\n" in text
    assert "offset" not in text  # left to follow the thickness, as in the preset


def test_noise_table_is_carried_through(tmp_path):
    from piezocantilever.config import load_noise_model, load_noise_table
    src = tmp_path / "in.toml"
    src.write_text('preset = "prc400"\n[noise]\nhooge_alpha = 1e-5\ncarrier_count = 1e9\n'
                   'temperature = "310 K"\n')
    out = write_config(load_config(src), tmp_path / "out.toml", noise=load_noise_table(src))
    assert load_noise_table(out) == load_noise_table(src)
    assert load_noise_model(out) == load_noise_model(src)
    nm = load_noise_model(out)
    assert (nm.hooge_alpha, nm.carrier_count, nm.temperature) == (1e-5, 1e9, 310.0)
    with pytest.raises(ConfigError, match="unknown key noise.colour"):
        write_config(presets.prc400(), tmp_path / "bad.toml", noise={"colour": 1})


def test_noise_model_from_a_table_with_overrides():
    from piezocantilever.config import noise_readout
    s = presets.prc400()
    table = {"temperature": "310 K", "amplifier_voltage_noise": "4 nV/Hz^0.5", "modes": 8}
    r = noise_readout(s, table)
    assert r.noise.temperature == 310.0 and r.noise.n_modes == 8
    assert r.noise.amplifier.voltage_density == pytest.approx(4e-9, rel=1e-12)
    assert r.sensor == s and r.geometry is None
    # overrides win; a bare number there is in the key's SI unit (as a flag's text)
    r = noise_readout(s, table, overrides={"temperature": "300", "modes": None})
    assert r.noise.temperature == 300.0 and r.noise.n_modes == 8
    with pytest.raises(ConfigError, match="--temperature = '300 m'.*dimension"):
        noise_readout(s, table, overrides={"temperature": "300 m"},
                      labels={"temperature": "--temperature"})
    with pytest.raises(ConfigError, match="noise.temperature = -1 K must be > 0 K"):
        noise_readout(s, table, overrides={"temperature": "-1"})
    # a resistor geometry: R = R_s legs l / w, N = p legs l w t_j (two legs by default)
    g = noise_readout(s, {"resistor_width": "5 um", "junction_depth": "0.2 um",
                          "sheet_resistance": "500 ohm", "doping": "1e25 m^-3"})
    lp = s.piezoresistor.length
    assert g.sensor.piezoresistor.resistance == pytest.approx(500 * 2 * lp / 5e-6)
    assert g.noise.carrier_count == pytest.approx(1e25 * 2 * lp * 5e-6 * 0.2e-6)
    with pytest.raises(ConfigError, match="needs noise.resistor_width"):
        noise_readout(s, {"sheet_resistance": "500 ohm"})


FLAGS = {"resistor_width": "--resistor-width", "junction_depth": "--junction-depth",
         "sheet_resistance": "--sheet-resistance", "resistivity": "--resistivity",
         "carrier_count": "--carrier-count", "doping": "--doping",
         "hooge_alpha": "--hooge-alpha"}


@pytest.mark.parametrize("table, overrides, match", [
    # a value is named by the flag that gave it, or by its key in the table
    ({}, {"resistor_width": "0.5 nm"}, r"^preset prc400: --resistor-width = 500 pm must be "
                                       r">= 1 nm$"),
    ({"resistor_width": "0.5 nm"}, {}, r"^preset prc400: noise.resistor_width = 500 pm must "
                                       r"be >= 1 nm$"),
    # an incomplete geometry: what it has, and both ways to give what it lacks
    ({}, {"resistor_width": "10 um"}, r"resistor geometry \(given: --resistor-width\) also "
                                      r"needs --junction-depth or noise.junction_depth; and "
                                      r"--sheet-resistance or noise.sheet_resistance, or "
                                      r"--resistivity or noise.resistivity$"),
    ({"resistor_width": "10 um", "sheet_resistance": "30 ohm"}, {"junction_depth": None},
     r"\(given: noise.sheet_resistance, noise.resistor_width\) also needs --junction-depth "
     r"or noise.junction_depth$"),
    ({"doping": "1e25 m^-3", "resistor_width": "10 um", "junction_depth": "0.3 um",
      "sheet_resistance": "30 ohm"}, {"carrier_count": "1e9"},
     r"give --carrier-count or noise.doping, not both"),
    ({"resistor_width": "10 um", "junction_depth": "0.3 um", "sheet_resistance": "30 ohm"},
     {"resistivity": "1e-5 ohm m"}, r"give noise.sheet_resistance or --resistivity, not both"),
    ({}, {"hooge_alpha": "1e-5"}, r"--hooge-alpha = 1e-05 needs a carrier count: give "
                                  r"--carrier-count or noise.carrier_count, or --doping or "
                                  r"noise.doping with a resistor geometry"),
])
def test_noise_messages_name_the_flag_or_the_key(table, overrides, match):
    from piezocantilever.config import noise_readout
    with pytest.raises(ConfigError, match=match):
        noise_readout(presets.prc400(), table, overrides=overrides, labels=FLAGS,
                      source="preset prc400")


@pytest.mark.parametrize("key, text, match", [
    ("temperature", '"1e5 K"', "noise.temperature = 100000 K is above 10000 K, beyond what "
                               "the model holds"),
    ("temperature", "0", "noise.temperature = 0 K must be > 0 K"),
    ("amplifier_voltage_noise", '"1e300 V/Hz^0.5"', r"noise.amplifier_voltage_noise = 1e\+300 "
                                                    r"V/Hz\^0.5 is above 1 V/Hz\^0.5"),
    ("resistor_width", '"1e-300 m"', "noise.resistor_width = 1e-300 m must be >= 1 nm"),
    ("carrier_count", "1e-3", "noise.carrier_count = 0.001 must be >= 1"),
    ("hooge_alpha", "2", "noise.hooge_alpha = 2 is above 1"),
    ("modes", "201", "noise.modes = 201 is above 200"),
    ("legs", "1001", "noise.legs = 1001 is above 1000"),
    ("legs", "0", "noise.legs = 0 must be >= 1"),
])
def test_noise_table_values_beyond_the_model_are_refused(tmp_path, key, text, match):
    from piezocantilever.config import load_noise_model, load_noise_table
    p = tmp_path / "c.toml"
    p.write_text(f'preset = "prc400"\n[noise]\n{key} = {text}\n')
    for read in (load_config, load_noise_table, load_noise_model):
        with pytest.raises(ConfigError, match=match) as info:
            read(p)
        assert "\n" not in str(info.value)


# a complete readout, every key given, so that a refusal can only be the value's range
READOUT = {"resistor_width": 1e-5, "junction_depth": 3e-7, "sheet_resistance": 30.0,
           "doping": 1e25, "hooge_alpha": 1e-5}


@pytest.mark.parametrize("key", sorted(NOISE_KEYS))
def test_the_flags_hold_the_library_s_noise_ranges(key):
    # the flag's text reaches the config as an override (cli.common.load_description)
    from piezocantilever.cli.main import build_parser
    from piezocantilever.config import noise_range, noise_readout
    lo, hi, inclusive = noise_range(key)
    parser = next(a for a in build_parser()._actions if a.dest == "command").choices["noise"]
    flag = next(a for a in parser._actions if a.dest == key).option_strings[0]
    whole = NOISE_KEYS[key] == "int"
    above = hi + 1 if whole else hi * (1 + 1e-9)
    below = lo - 1 if whole else (lo * (1 - 1e-9) if lo > 0 else -1e-300)
    table = dict(READOUT)
    table.pop({"carrier_count": "doping", "resistivity": "sheet_resistance"}.get(key, key), None)
    for v, ok in ((hi, True), (above, False), (below, False), (lo, inclusive)):
        value = int(v) if whole else float(v)
        try:
            noise_readout(presets.prc400(), table, labels={key: flag},
                          overrides={key: str(value) if whole else repr(value)})
            by_flag = True
        except ConfigError as exc:
            assert f"{flag} = " in str(exc)
            by_flag = False
        try:
            noise_readout(presets.prc400(), dict(table, **{key: value}))
            by_table = True
        except ConfigError as exc:
            assert f"noise.{key} = " in str(exc)
            by_table = False
        assert by_flag == by_table == ok, (key, value)


@pytest.mark.slow
def test_the_noise_ranges_keep_every_formula_finite():
    # every corner of the geometry's ranges, with the other sources all at their
    # largest or all at their smallest: the budget and the resolution stay finite
    import itertools

    from piezocantilever.config import NOISE_RANGES, noise_readout
    from piezocantilever.readout.noise import resolution
    s = presets.prc400()
    geometry = ["resistivity", "resistor_width", "junction_depth", "legs", "doping"]
    others = ["temperature", "hooge_alpha", "amplifier_voltage_noise",
              "amplifier_current_noise", "amplifier_voltage_corner",
              "amplifier_current_corner", "completion_resistance", "base_acceleration_noise",
              "base_displacement_noise"]
    for ends in itertools.product((0, 1), repeat=len(geometry)):
        for top in (0, 1):
            table = {k: NOISE_RANGES[k][e] for k, e in zip(geometry, ends)}
            table.update({k: NOISE_RANGES[k][1] if top else (NOISE_RANGES[k][0] or 1e-300)
                          for k in others})
            rc = noise_readout(s, table)
            r = resolution(rc.sensor, rc.noise, band=(1.0, 1e5), points=100)
            values = [r.mdf_dynamic, r.mdf_static, r.mdf_lumped, r.total_rms,
                      *r.rms.values(), *r.power.values()]
            assert all(math.isfinite(v) for v in values), table


_TOML_VALUES = st.one_of(
    st.integers(-10 ** 30, 10 ** 30), st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(), st.text(max_size=30),
    st.sampled_from(["400 um", "3.5 um", "1e300 m", "-1 m", "0 kg", "169 GPa", "2 V",
                     "1e-7", "9**9**9 um", "nan um", "5 um/s", "0.5", "1e-320 m"]),
    st.lists(st.floats(0.1, 1e4), max_size=3))
_TOML_KEYS = st.sampled_from([
    "cantilever.length", "cantilever.width", "cantilever.thickness", "cantilever.tip_mass",
    "material.youngs_modulus", "material.density", "material.poisson_ratio",
    "piezoresistor.start", "piezoresistor.end", "piezoresistor.offset",
    "piezoresistor.stress_state", "piezoresistor.geometric_term", "piezoresistor.resistance",
    "bridge.bias", "bridge.active_arms", "bridge.gain", "damping.quality_factor",
    "noise.temperature", "noise.modes", "noise.hooge_alpha", "colour.hue", "cantilever.mass"])


def _toml_value(v) -> str:
    import json
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v == math.inf else "-inf" if v == -math.inf
                                     else repr(v))
    if isinstance(v, list):
        return "[" + ", ".join(repr(x) for x in v) + "]"
    return json.dumps(v) if isinstance(v, str) else str(v)


@pytest.mark.slow
@given(entries=st.dictionaries(_TOML_KEYS, _TOML_VALUES, max_size=6),
       preset=st.booleans(), junk=st.text(max_size=12))
@settings(max_examples=200, deadline=None)
def test_any_config_text_gives_a_sensor_or_one_line_error(entries, preset, junk):
    tables: dict = {}
    for k, v in entries.items():
        t, _, f = k.partition(".")
        tables.setdefault(t, {})[f] = v
    text = ('preset = "prc400"\n' if preset else "") + "".join(
        f"[{t}]\n" + "".join(f"{f} = {_toml_value(v)}\n" for f, v in fields.items())
        for t, fields in tables.items()) + junk
    try:
        s = load_config_text(text)
    except ConfigError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg.strip() and "Traceback" not in msg
        return
    assert isinstance(s, Sensor) and math.isfinite(s.stiffness) and s.stiffness > 0
