"""The estimation study, quick mode: files, targets, and the physics it must show."""

import pytest

from piezocantilever.studies import estimation


@pytest.mark.slow
def test_quick_study(tmp_path):
    s = estimation.run(tmp_path, quick=True, progress=lambda m: None)
    for f in ("estimation_table.csv", "estimation_signals.png", "estimation_errors.png"):
        assert (tmp_path / f).stat().st_size > 0
    r = s["results"]
    # issue 3 targets
    assert abs(r["step"]["kalman"]["static_error_relative"]) < 0.005
    assert abs(r["step"]["inverse"]["static_error_relative"]) < 0.005
    assert r["step"]["kalman"]["settling_s"] < 100e-6
    assert r["step"]["inverse"]["settling_s"] < 100e-6
    assert s["offline_chirp_ratio_to_floor"] < 1.5
    # the LPM baseline is off by its closed-form factor, about -17 % here (theory section 5)
    assert -0.20 < s["lpm_static_error_relative"] < -0.14
    lines = (tmp_path / "estimation_table.csv").read_text().splitlines()
    assert len(lines) == 1 + 5 * len(estimation.METHOD_RUNS)
