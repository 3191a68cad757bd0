"""--columns: which file column holds which record column, and its unit."""

from __future__ import annotations

import numpy as np
import pytest

from piezocantilever.errors import InputError, UnitError
from piezocantilever.io import Column, Schema, parse_columns_option, read_table

SCHEMA = Schema("record", (Column("time", "s"), Column("voltage", "V"),
                           Column("base_position", "m", required=False)))


def _csv(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(map(str, r)) for r in rows)
                    + "\n")
    return path


def test_a_header_with_its_own_unit_is_mapped_and_converted(tmp_path):
    p = _csv(tmp_path / "a.csv", ["t", "deflection signal [mV]", "z [nm]"],
             [(0, 1.5, 10), (1e-3, 2.5, 20), (2e-3, 3.5, 30)])
    tab = read_table(p, SCHEMA, columns="time=t,voltage=deflection signal [mV],"
                                        "base_position=z [nm]")
    assert np.array_equal(tab["voltage"], np.array([1.5, 2.5, 3.5]) * 1e-3)
    assert np.allclose(tab["base_position"], [1e-8, 2e-8, 3e-8], rtol=1e-15)
    assert np.array_equal(tab["time"], [0, 1e-3, 2e-3])


def test_a_bare_header_takes_the_unit_given_with_the_mapping(tmp_path):
    p = _csv(tmp_path / "a.csv", ["t", "defl"], [(0, 1), (1, 2)])
    tab = read_table(p, SCHEMA, columns={"time": "t [ms]", "voltage": "defl [mV]"})
    assert np.array_equal(tab["time"], [0.0, 1e-3]) and np.array_equal(tab["voltage"],
                                                                        [1e-3, 2e-3])


def test_a_toml_columns_table(tmp_path):
    p = _csv(tmp_path / "a.csv", ["t", "defl"], [(0, 1), (1, 2)])
    (tmp_path / "c.toml").write_text('[columns]\ntime = "t"\nvoltage = "defl [uV]"\n')
    tab = read_table(p, SCHEMA, columns=tmp_path / "c.toml")
    assert np.array_equal(tab["voltage"], [1e-6, 2e-6])


def test_a_mapped_column_replaces_one_of_the_same_name(tmp_path):
    p = _csv(tmp_path / "a.csv", ["time", "voltage", "v2 [mV]"], [(0, 9, 1), (1, 9, 2)])
    tab = read_table(p, SCHEMA, columns="voltage=v2 [mV]")
    assert np.array_equal(tab["voltage"], [1e-3, 2e-3])


@pytest.mark.parametrize("spec, match", [
    ("volts=v", "names 'volts', which record files do not have"),
    ("voltage", "must read NAME=HEADER"),
    ("time=t,voltage=t", "gives the file column 't' to both"),
    ("voltage=nothere", "--columns names voltage=nothere, but the header has no such"),
    ("time=t,voltage=v [parsec]", "voltage"),
])
def test_bad_mappings_are_one_line_refusals(tmp_path, spec, match):
    p = _csv(tmp_path / "a.csv", ["t", "v"], [(0, 1), (1, 2)])
    with pytest.raises((InputError, UnitError), match=match):
        read_table(p, SCHEMA, columns=spec)


def test_the_unit_in_the_header_and_in_units_conflict(tmp_path):
    p = _csv(tmp_path / "a.csv", ["t", "v [mV]"], [(0, 1), (1, 2)])
    with pytest.raises(InputError, match="given both in the file"):
        read_table(p, SCHEMA, columns="time=t,voltage=v [mV]", units="voltage=V")


def test_parse_columns_option_reads_units():
    assert parse_columns_option("voltage=deflection signal [mV], time=t") == {
        "voltage": ("deflection signal [mV]", "mV"), "time": ("t", None)}


def test_characterize_and_estimate_force_read_a_record_through_columns(tmp_path, capsys):
    """The issue's record: a header ``z [nm]``, ``deflection signal [mV]``."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "characterization"))
    from synthetic import curve
    from piezocantilever import presets
    from piezocantilever.cli.main import main
    from piezocantilever.readout import static_sensitivity
    sensor = presets.prc400()
    a, f, _, _ = curve(k=sensor.stiffness, E_star=2e5, noise=5e-11, offset=0.0, drift=0.0)
    t = np.arange(a.size) / 1000.0
    v = f * float(static_sensitivity(sensor))
    path = tmp_path / "r.csv"
    with open(path, "w") as fh:
        fh.write("t,z [nm],deflection signal [mV]\n")
        np.savetxt(fh, np.column_stack([t, a * 1e9, v * 1e3]), delimiter=",", fmt="%.17g")
    spec = "time=t,base_position=z [nm],voltage=deflection signal [mV]"
    rc = main(["characterize", "--preset", "prc400", "--data", str(path), "--columns", spec,
               "--tip-radius", "5e-6", "--out", str(tmp_path / "o"), "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    rc = main(["estimate-force", "--preset", "prc400", "--data", str(path), "--columns",
               spec, "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    rc = main(["characterize", "--preset", "prc400", "--data", str(path), "--tip-radius",
               "5e-6", "--out", str(tmp_path / "o2")])
    cap = capsys.readouterr()
    assert rc == 2 and "--columns NAME=HEADER" in cap.err


def test_a_fallback_mapping_passes_over_headers_the_file_lacks(tmp_path):
    from piezocantilever.io import FallbackColumns
    p = _csv(tmp_path / "a.csv", ["t", "defl"], [(0, 1), (1, 2)])
    mapping = {"time": "t [ms]", "voltage": "defl [mV]", "base_position": "z [nm]"}
    # a config's table: z is not in this file, and the rest applies
    tab = read_table(p, SCHEMA, columns=FallbackColumns(mapping))
    assert np.array_equal(tab["time"], [0.0, 1e-3]) and "base_position" not in tab.columns
    # the flag's mapping names headers the file must have
    with pytest.raises(InputError, match="base_position=z \\[nm\\], but the header has no"):
        read_table(p, SCHEMA, columns=mapping)
