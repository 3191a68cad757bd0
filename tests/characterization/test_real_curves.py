"""Real AFM force curves (tests/data/afm, afmformats' MIT-licensed files):
our voltage route against nanite's Hertz fit, run here on the same curves.

Each curve becomes a voltage record of a cantilever of the curve's
stiffness, with a bridge offset and a drift in time, and is identified whole
(approach and retract, no segment column); nanite fits the recorded force
and tip position with its default preprocessing and fit
(benchmarks/validate_characterization.py says which).
"""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("nanite")
pytest.importorskip("afmformats")

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def V():
    spec = importlib.util.spec_from_file_location(
        "validate_characterization", ROOT / "benchmarks" / "validate_characterization.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def curves(V):
    found = V.load_curves(ROOT / "tests" / "data" / "afm")
    assert len(found) == 13
    return found


@pytest.fixture(scope="module")
def reference(V, curves):
    return {name: V.nanite_fit(d) for name, _, d in curves}


def _agreement(ratios):
    dev = np.abs(np.array(ratios) - 1.0)
    return float(np.mean(dev < 0.15)), float(np.median(dev))


REFUSALS = ("modulus not determined", "too few points in contact", "no contact reached")


def _reference_determined(V, d, reference_e) -> bool:
    """nanite's own modulus moves by less than 30 % between its weighted and
    unweighted fits: the reference itself is fixed by the data."""
    return abs(V.nanite_fit(d, weight_cp=0)["E"] / reference_e - 1.0) <= 0.3


def _fit(V, d, **record):
    from piezocantilever.characterization import FitOptions, identify_record
    sensor, t, v, a, _ = V.voltage_record(d, **record)
    return identify_record(sensor, FitOptions(model="hertz", tip_radius=V.TIP_RADIUS,
                                              poisson=V.POISSON), t=t, voltage=v, advance=a,
                           source="curve")


def test_agreement_with_nanite_at_the_same_weighting(V, curves, reference):
    # offset and drift, no added noise: the comparison is of the data handling
    # (segments, baseline, contact point, weighting). nanite runs with the
    # contact-point weighting ours reports (theory 13.6); a curve is either
    # reported or refused with its reason (theory 13.6), never failed otherwise
    ratios, ratios_default, refused = [], [], []
    for name, _, d in curves:
        r = _fit(V, d, noise=False)
        if not r.ok:
            assert r.status[len("failed: "):].startswith(REFUSALS), (name, r.status)
            refused.append(name)
            continue
        E = r.values["youngs_modulus"]
        nanite = V.nanite_fit(d, weight_cp=r.info["contact_weight_m"])["E"]
        ratios.append(E / nanite)
        ratios_default.append(E / reference[name]["E"])
    assert len(ratios) >= 7, refused
    within, median = _agreement(ratios)
    assert within >= 0.85, ratios
    assert median < 0.05, ratios
    # and against nanite's own default (a fixed 1 um weighting)
    assert _agreement(ratios_default)[1] < 0.05, ratios_default


def test_refused_curves_are_those_whose_modulus_the_data_do_not_fix(V, curves, reference):
    # a refusal is right when nanite's own answer moves with its weighting
    # (weighted against unweighted by more than 30 %), or ours is uncertain
    # beyond the bound of theory 13.6
    for name, _, d in curves:
        r = _fit(V, d, noise=False)
        if r.ok:
            continue
        unweighted = V.nanite_fit(d, weight_cp=0)["E"]
        moves = abs(unweighted / reference[name]["E"] - 1.0) > 0.3
        assert moves or "relative standard error" in r.status, (name, r.status)


def test_agreement_under_the_sensor_noise_with_nanite_on_the_same_noise(V, curves):
    # the sensor's own white noise added: nanite fits the same noisy force, at
    # the weighting ours reports; judged where nanite's own answer does not
    # move with its weighting
    ratios = []
    for name, _, d in curves:
        r = _fit(V, d, seed=1)
        if not r.ok:
            assert r.status[len("failed: "):].startswith(REFUSALS), (name, r.status)
            continue
        if not _reference_determined(V, d, V.nanite_fit(d)["E"]):
            continue
        ref = V.nanite_fit(V.with_noise(d, seed=1), weight_cp=r.info["contact_weight_m"])["E"]
        ratios.append(r.values["youngs_modulus"] / ref)
    assert len(ratios) >= 6, ratios
    within, median = _agreement(ratios)
    assert median < 0.05, ratios
    assert within >= 0.8, ratios


def test_short_coarse_curves_are_refused_with_the_reason(V, curves, reference):
    # the QI curves: a few dozen of 300 samples in contact, and nanite's own
    # modulus changes 30-fold and more between its weighted and unweighted
    # fits: the data do not determine it
    qi = [(name, d) for name, _, d in curves if "qi-data" in name]
    assert len(qi) == 4
    for name, d in qi:
        assert d["force"].size == 600 or d["force"].size == 597
        ratio = V.nanite_fit(d, weight_cp=0)["E"] / reference[name]["E"]
        assert ratio > 10, (name, ratio)
        r = _fit(V, d, noise=False)
        assert not r.ok and r.status[len("failed: "):].startswith(REFUSALS[:2]), r.status
        assert r.quality["flags"] and r.values["youngs_modulus"] is None


def test_either_sign_of_the_position_and_a_flipped_voltage(V, curves):
    from piezocantilever.characterization import IdentificationError
    for name, _, d in curves:
        plain = V.ours(d, noise=False)
        flipped = V.ours(d, noise=False, base_sign=-1)
        assert flipped["status"] == plain["status"], name
        if plain["E"] is not None:
            assert flipped["E"] == pytest.approx(plain["E"], rel=1e-9), name
            assert math.isfinite(plain["E"])
        if "qi-data" in name:
            # a rise of a few noise levels: refused, as a flip or as no contact
            try:
                res = V.ours(d, noise=False, voltage_sign=-1)
            except IdentificationError as exc:
                assert "sign is flipped" in str(exc)
            else:
                assert res["status"].startswith("failed: no contact"), (name, res)
            continue
        with pytest.raises(IdentificationError, match="sign is flipped"):
            V.ours(d, noise=False, voltage_sign=-1)
