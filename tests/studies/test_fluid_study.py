"""The fluid study's numbers (theory 16): its media order, its accuracy claims,
the Kalman comparison and the V_b^2 law of the self-heating."""

import pytest

from piezocantilever.io.naming import snake_keys
from piezocantilever.studies import fluid


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    out = tmp_path_factory.mktemp("fluid")
    # the keys as reproduce writes them into summary.json
    s = snake_keys(fluid.run(out, quick=True, progress=lambda message: None))
    s["_out"] = out
    return s


def test_files_are_written(summary):
    for name in summary["figures"] + summary["tables"]:
        assert (summary["_out"] / name).stat().st_size > 0


def test_media_lower_the_resonance_and_q(summary):
    m = summary["media"]
    f = {k: v["fluid_frequency_hz"][0] for k, v in m.items()}
    q = {k: v["quality_factor"][0] for k, v in m.items()}
    assert f["water"] < f["air"] < f["vacuum"] and q["water"] < 5 < q["air"] < q["vacuum"]
    for name in ("air", "water"):
        assert m[name]["dpm8_max_magnitude_error"] < 0.02
        assert m[name]["dpm8_max_phase_error_deg"] < 2.0


def test_kalman_designed_for_water_wins(summary):
    k = summary["kalman_step_water"]
    assert abs(k["designed_for_water"]["max_error"]) < 5e-3
    assert k["designed_for_vacuum"]["max_error"] > 0.03


def test_self_heating_scales_with_bias_squared(summary):
    heat = summary["self_heating"]
    for medium in ("vacuum", "air", "water"):
        one, two = heat[medium]["1_v"], heat[medium]["2_v"]
        assert two["max_temperature_rise_k"] == pytest.approx(
            4 * one["max_temperature_rise_k"], rel=1e-9)
    assert (heat["vacuum"]["2_v"]["max_temperature_rise_k"]
            > heat["air"]["2_v"]["max_temperature_rise_k"]
            > heat["water"]["2_v"]["max_temperature_rise_k"])
