"""Sample characterization on synthetic curves built from the closed forms
of the contact laws (tests/characterization/synthetic.py), through the
library and the command line."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from piezocantilever import presets
from piezocantilever.beam.static import slope_difference_per_force
from piezocantilever.characterization import (Curve, FitOptions, IdentificationError,
                                              identify_curve, make_law)
from piezocantilever.cli.main import main
from piezocantilever.readout.piezoresistor import voltage_per_slope

from synthetic import curve, hertz_force, sneddon_from_contact_radius

SENSOR = presets.prc400()
S_STATIC = voltage_per_slope(SENSOR) * slope_difference_per_force(SENSOR)


# -- the laws -----------------------------------------------------------------
def test_sneddon_sphere_matches_its_contact_radius_form_and_tends_to_hertz():
    R, E = 5e-6, 1e3
    a = np.linspace(0.01, 0.95, 50) * R
    d, f = sneddon_from_contact_radius(a, E, R)
    law = make_law("sneddon-sphere", tip_radius=R)
    assert law.force(d, E) == pytest.approx(f, rel=1e-9)
    small = np.array([1e-4, 1e-3]) * R
    assert law.force(small, E) == pytest.approx(hertz_force(small, E, R), rel=2e-3)
    # contact stiffness 2 a E*
    h = 1e-6 * d
    num = (law.force(d + h, E) - law.force(d - h, E)) / (2 * h)
    assert num == pytest.approx(2 * a * E, rel=1e-5)


@pytest.mark.parametrize("model, coef", [("cone", 2 / math.pi), ("pyramid", 0.7453)])
def test_sharp_tips(model, coef):
    law = make_law(model, half_angle=math.radians(35))
    d = np.array([1e-7, 1e-6])
    assert law.force(d, 1e3) == pytest.approx(coef * math.tan(math.radians(35)) * 1e3 * d ** 2)


# -- accuracy with every artefact ------------------------------------------------
RATE = 1000.0  # samples per second of the synthetic records


def _force_curve(seed=0, **kw):
    a, f, x0, _ = curve(seed=seed, **kw)
    t = np.arange(a.size) / kw.get("rate", RATE)
    return Curve(source=f"synthetic {seed}", force=f, advance=a, t=t,
                 stiffness=kw.get("k", 0.02)), x0


@pytest.mark.parametrize("contact", ["threshold", "piecewise"])
def test_hertz_with_offset_drift_noise_adhesion(contact):
    c, x0 = _force_curve(adhesion=2e-10, noise=2e-11, drift=4e-10)
    r = identify_curve(c, FitOptions(model="hertz", tip_radius=5e-6, poisson=0.5,
                                     contact=contact))
    assert r.ok
    assert r.values["reduced_modulus"] == pytest.approx(2e3, rel=0.02)
    assert r.values["youngs_modulus"] == pytest.approx(2e3 * 0.75, rel=0.02)
    assert abs(r.values["contact_point"] - x0) < 4 * r.uncertainties["contact_point"]
    # the offset is the baseline's value at the trend's reference time
    t_ref = r.info["trend"]["reference_time_s"]
    assert r.values["baseline_offset"] == pytest.approx(3e-9 + 4e-10 * t_ref, abs=1e-11)
    # the drift comes from the parts out of contact of approach and retract
    assert r.info["trend"]["drift_n_per_s"] == pytest.approx(4e-10, rel=0.05)


def test_slope_in_position_is_left_by_drift_and_removed_by_slope():
    c, _ = _force_curve(slope=2e-4, drift=4e-10)
    kept = identify_curve(c, FitOptions(model="hertz", tip_radius=5e-6))
    assert kept.info["trend"]["slope_n_per_m"] == 0.0
    assert kept.info["trend"]["slope_fitted_n_per_m"] == pytest.approx(2e-4, rel=0.05)
    assert "baseline_not_flat" in kept.quality["flags"]
    r = identify_curve(c, FitOptions(model="hertz", tip_radius=5e-6, baseline="slope"))
    assert r.values["baseline_slope"] == pytest.approx(2e-4, rel=0.05)
    assert r.info["trend"]["drift_n_per_s"] == pytest.approx(4e-10, rel=0.05)
    assert r.values["reduced_modulus"] == pytest.approx(2e3, rel=0.02)


@pytest.mark.parametrize("model, kw, law", [
    ("spring", {}, lambda d: 0.05 * np.maximum(d, 0)),
    ("sneddon-sphere", {"tip_radius": 2e-6},
     lambda d: make_law("sneddon-sphere", tip_radius=2e-6).force(d, 2e3)),
    ("cone", {"half_angle": math.radians(35)},
     lambda d: 2 / math.pi * math.tan(math.radians(35)) * 2e3 * np.maximum(d, 0) ** 2),
    ("pyramid", {"half_angle": math.radians(35)},
     lambda d: 0.7453 * math.tan(math.radians(35)) * 2e3 * np.maximum(d, 0) ** 2),
])
def test_other_laws(model, kw, law):
    c, x0 = _force_curve(law=law)
    r = identify_curve(c, FitOptions(model=model, **kw))
    key = "stiffness" if model == "spring" else "reduced_modulus"
    true = 0.05 if model == "spring" else 2e3
    assert r.values[key] == pytest.approx(true, rel=0.02)


def test_retract_segment_and_soft_rise():
    c, _ = _force_curve(soft_rise=5e-11)
    r = identify_curve(c, FitOptions(model="hertz", tip_radius=5e-6, segment="retract"))
    assert r.ok and r.values["reduced_modulus"] == pytest.approx(2e3, rel=0.03)


def test_flipped_base_detected_and_positive():
    c, _ = _force_curve()
    flipped = Curve(source="f", force=c.force, advance=-c.advance, stiffness=c.stiffness)
    from piezocantilever.characterization import RawCurve, prepare_curve
    raw = RawCurve("f", {"force": c.force, "base_position": -c.advance})
    cur = prepare_curve(raw, spring_constant=0.02)
    assert cur.base_sign == -1
    r = identify_curve(cur, FitOptions(model="hertz", tip_radius=5e-6))
    assert r.values["reduced_modulus"] == pytest.approx(2e3, rel=0.02)
    # and never a negative modulus when fitted as recorded
    r2 = identify_curve(flipped, FitOptions(model="hertz", tip_radius=5e-6))
    assert not r2.ok or r2.values["reduced_modulus"] >= 0


def test_uncertainty_coverage():
    # 200 seeds: ~68 % within 1 sigma, ~95 % within 2 sigma (binomial bounds
    # at about 3 standard deviations of the count)
    z = []
    for seed in range(200):
        c, x0 = _force_curve(seed=seed, n_app=400, n_ret=0, noise=5e-11)
        r = identify_curve(c, FitOptions(model="hertz", tip_radius=5e-6))
        z.append((r.values["reduced_modulus"] - 2e3) / r.uncertainties["reduced_modulus"])
    z = np.abs(np.array(z))
    assert 0.58 < np.mean(z < 1) < 0.78
    assert 0.90 < np.mean(z < 2) < 0.99


def test_no_contact_is_failed_not_reported():
    a = np.linspace(0, 4e-6, 1000)
    f = 1e-9 + np.random.default_rng(0).normal(0, 2e-11, a.size)
    r = identify_curve(Curve("flat", f, a, 0.02), FitOptions(model="hertz", tip_radius=5e-6))
    assert not r.ok and "no contact" in r.status and r.values["reduced_modulus"] is None
    with pytest.raises(IdentificationError, match="no contact"):
        identify_curve(Curve("flat", f, a, 0.02), FitOptions(model="hertz", tip_radius=5e-6),
                       raise_on_failure=True)


# -- the voltage route through the command line ---------------------------------
def _write_voltage_csv(path, *, seed=0, rate=2000.0, header_units=False, drop=None,
                       **kw):
    a, f, x0, _ = curve(seed=seed, k=SENSOR.stiffness, E_star=2e5, R=5e-6, noise=5e-11,
                        offset=0.0, slope=0.0, travel=4e-6, **kw)
    t = np.arange(a.size) / rate
    v = f * S_STATIC + 2e-3 + 1e-4 * t  # bridge offset and drift
    rows = np.arange(a.size)
    if drop is not None:
        rows = rows[rows % 10 != 9]
    if header_units:
        df = pd.DataFrame({"time": t[rows], "voltage [mV]": v[rows] * 1e3,
                           "base_position [nm]": a[rows] * 1e9})
    else:
        df = pd.DataFrame({"time": t[rows], "voltage": v[rows], "base_position": a[rows]})
    df.to_csv(path, index=False)
    return x0


def _run(argv, capsys):
    rc = main(argv)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


@pytest.mark.parametrize("header_units", [False, True])
def test_cli_voltage_route_json_contract(tmp_path, capsys, header_units):
    _write_voltage_csv(tmp_path / "c.csv", header_units=header_units)
    rc, out, err = _run(["characterize", "--preset", "prc400", "--data",
                         str(tmp_path / "c.csv"), "--model", "hertz", "--tip-radius", "5e-6",
                         "--poisson", "0.5", "--out", str(tmp_path / "o"), "--json"], capsys)
    assert rc == 0, err
    doc = json.loads(out)
    for key in ("model", "status", "segment", "values", "uncertainties", "units", "quality",
                "fit_range_m", "n_points", "version"):
        assert key in doc
    assert doc["status"] == "ok"
    assert doc["values"]["reduced_modulus"] == pytest.approx(2e5, rel=0.02)
    assert doc["units"]["youngs_modulus"] == "Pa"
    assert doc["method"]["force_estimate"] == "quasi-static"
    assert set(doc["uncertainties"]) == set(doc["values"])
    fit = pd.read_csv(tmp_path / "o" / "fit.csv")
    assert list(fit.columns) == ["indentation_m", "force_n", "fitted_n", "residual_n"]
    assert (tmp_path / "o" / "force_indentation.png").is_file()
    json.loads((tmp_path / "o" / "identification.json").read_text())


@pytest.mark.parametrize("setup, argv_extra, match", [
    ("missing", [], "needs one of the columns base_position"),
    ("units", ["--units", "voltage=nm"], "voltage"),
    ("nan", [], "NaN"),
    ("short", [], "at least 20"),
    ("gap", [], "row"),
    ("flat", [], "no contact"),
    ("flipped", ["--base-sign", "+1"], "sign is flipped"),
    ("ok", ["--tip-radius", None], "tip radius"),
])
def test_cli_refusals_exit_2(tmp_path, capsys, setup, argv_extra, match):
    p = tmp_path / "c.csv"
    _write_voltage_csv(p, drop=True if setup == "gap" else None)
    df = pd.read_csv(p)
    if setup == "missing":
        df = df.drop(columns=["base_position"])
    elif setup == "nan":
        df.loc[17, "voltage"] = np.nan
    elif setup == "short":
        df = df.iloc[:10]
    elif setup == "flat":
        df["voltage"] = 2e-3 + np.random.default_rng(1).normal(0, 1e-7, len(df))
    elif setup == "flipped":
        df["base_position"] = -df["base_position"]
    df.to_csv(p, index=False)
    argv = ["characterize", "--preset", "prc400", "--data", str(p), "--model", "hertz",
            "--tip-radius", "5e-6", "--out", str(tmp_path / "o")]
    if argv_extra[-1:] == [None]:
        argv = [x for x in argv if x not in ("--tip-radius", "5e-6")]
    else:
        argv += argv_extra
    rc, out, err = _run(argv, capsys)
    assert rc == 2
    assert match in err and "Traceback" not in err
    if setup in ("missing", "nan", "gap", "short", "flat"):
        assert "c.csv" in err


def test_cli_batch_folder_goes_on_past_failures(tmp_path, capsys):
    d = tmp_path / "curves"
    d.mkdir()
    for i in range(3):
        _write_voltage_csv(d / f"c{i}.csv", seed=i)
    (d / "broken.csv").write_text("time,voltage\n0,1\n")
    rc, out, err = _run(["characterize", "--preset", "prc400", "--data", str(d), "--model",
                         "hertz", "--tip-radius", "5e-6", "--out", str(tmp_path / "o"),
                         "--json"], capsys)
    assert rc == 0, err
    doc = json.loads(out)
    assert doc["summary"]["n_ok"] == 3 and doc["summary"]["n_failed"] == 1
    table = pd.read_csv(tmp_path / "o" / "curves.csv")
    assert set(table["status"].str.split(":").str[0]) == {"ok", "failed"}
    assert "reduced_modulus_pa" in table.columns
    assert (tmp_path / "o" / "modulus_histogram.png").is_file()


def test_hdf5_one_group_per_curve_with_positions(tmp_path, capsys):
    import h5py
    with h5py.File(tmp_path / "map.h5", "w") as h:
        for i in range(4):
            a, f, _, _ = curve(seed=i)
            g = h.create_group(f"curve_{i:02d}")
            g.create_dataset("force", data=f).attrs["unit"] = "N"
            g.create_dataset("base_position", data=a * 1e6).attrs["unit"] = "um"
            g.attrs["spring_constant"] = 0.02
            g.attrs["position_x"], g.attrs["position_y"] = 1e-6 * (i % 2), 1e-6 * (i // 2)
    rc, out, err = _run(["characterize", "--data", str(tmp_path / "map.h5"), "--model",
                         "hertz", "--tip-radius", "5e-6", "--out", str(tmp_path / "o"),
                         "--json"], capsys)
    assert rc == 0, err
    doc = json.loads(out)
    vals = [c["values"]["reduced_modulus"] for c in doc["curves"]]
    assert vals == pytest.approx([2e3] * 4, rel=0.02)
    assert (tmp_path / "o" / "modulus_map.png").is_file()


# -- segments, orientation, drift and drag, short curves ---------------------------
@pytest.mark.parametrize("lag", [0.0, 3.0, 12.0])
def test_approach_ends_at_the_command_reversal_of_a_lagged_stage(lag):
    from piezocantilever.characterization.segments import split_segments
    from synthetic import lagged
    n_app = 1200
    command = np.concatenate([np.linspace(0, 4e-6, n_app), np.linspace(4e-6, 0, 900)])
    a = lagged(command, lag) + np.random.default_rng(3).normal(0, 1e-10, command.size)
    segs = split_segments(a)
    # the position peaks about lag * ln 2 samples late; the approach does not
    assert abs(segs.approach[1] - n_app) <= 2, (segs, lag)
    assert segs.retract[0] >= segs.approach[1]


def test_a_hold_at_the_top_is_a_dwell():
    from piezocantilever.characterization.segments import split_segments
    a = np.concatenate([np.linspace(0, 3e-6, 800), np.full(400, 3e-6),
                        np.linspace(3e-6, 0, 800)])
    segs = split_segments(a + np.random.default_rng(0).normal(0, 5e-11, a.size))
    assert abs(segs.approach[1] - 800) <= 2
    assert abs(segs.retract[0] - 1200) <= 3
    only = split_segments(np.linspace(0, 3e-6, 500))
    assert only.approach == (0, 500)


def test_drift_is_told_from_the_viscous_drag():
    # drag c v / (h + h_eff) on the lever, opposite on approach and retract,
    # with a drift in time: the drag is found and kept in the force, the drift
    # removed. Their linear parts trade against each other within the noise
    # (h_eff is loosely determined), so the drift comes out to 20 %
    a, f, x0, _ = curve(drift=4e-10, noise=1e-11, contact_at=0.75)
    t = np.arange(a.size) / RATE
    v = np.gradient(a, t)
    h = np.maximum(x0 - a, 0.0)
    f = f + 1e-10 * v / (h + 2e-6)  # 0.13 nN at contact, 50 pN at the far end
    r = identify_curve(Curve("drag", f, a, 0.02, t=t), FitOptions(model="hertz",
                                                                  tip_radius=5e-6))
    assert r.info["trend"]["drag_height_m"] is not None
    assert r.info["trend"]["drift_n_per_s"] == pytest.approx(4e-10, rel=0.2)
    assert r.values["reduced_modulus"] == pytest.approx(2e3, rel=0.03)


def test_contact_point_weighting_does_not_bias_a_law_that_holds():
    c, x0 = _force_curve(noise=1e-12, drift=0.0)
    for width in (0.0, None, 1e-6):
        r = identify_curve(c, FitOptions(model="hertz", tip_radius=5e-6,
                                         contact_weight=width))
        assert r.values["reduced_modulus"] == pytest.approx(2e3, rel=2e-3), width
        # the default: a tenth of the fitted depth (theory 13.6), reported
        depth = r.fit_range_m[1]
        expected = 0.1 * depth if width is None else width
        assert r.info["contact_weight_m"] == pytest.approx(expected, rel=0.02)


def test_short_coarse_voltage_record_is_fitted():
    # 300 approach samples, a few dozen in contact, at 10 kHz
    rate = 10e3
    a, f, x0, _ = curve(k=SENSOR.stiffness, E_star=2e5, R=5e-6, n_app=300, n_ret=300,
                        contact_at=0.9, noise=3e-10, offset=0.0, drift=0.0, rate=rate)
    t = np.arange(a.size) / rate
    v = f * S_STATIC + 2e-3 + 1e-3 * t
    from piezocantilever.characterization import identify_record
    r = identify_record(SENSOR, FitOptions(model="hertz", tip_radius=5e-6), t=t, voltage=v,
                        advance=a)
    assert r.ok, r.status
    assert r.values["reduced_modulus"] == pytest.approx(2e5, rel=0.1)
    assert "too_few_contact_points" in r.quality["flags"]


def test_flipped_voltage_is_refused_and_force_sign_undoes_it():
    from piezocantilever.characterization import identify_record
    rate = 2000.0
    a, f, x0, _ = curve(k=SENSOR.stiffness, E_star=2e5, R=5e-6, noise=5e-11, offset=0.0,
                        drift=0.0, travel=4e-6, rate=rate)
    t = np.arange(a.size) / rate
    v = -(f * S_STATIC + 2e-3 + 1e-4 * t)
    opts = FitOptions(model="hertz", tip_radius=5e-6)
    with pytest.raises(IdentificationError, match="sign is flipped"):
        identify_record(SENSOR, opts, t=t, voltage=v, advance=a)
    with pytest.raises(IdentificationError, match="sign is flipped"):
        identify_record(SENSOR, opts, t=t, voltage=v, advance=-a)
    r = identify_record(SENSOR, opts, t=t, voltage=v, advance=-a, force_sign=-1)
    assert r.ok and r.info["base_sign"] == -1
    assert r.values["reduced_modulus"] == pytest.approx(2e5, rel=0.02)


def test_a_slow_tilt_is_no_contact():
    a = np.concatenate([np.linspace(0, 4e-6, 1500), np.linspace(4e-6, 0, 1500)])
    t = np.arange(a.size) / RATE
    f = 1e-9 + 5e-11 * t + 2e-5 * a + np.random.default_rng(2).normal(0, 2e-11, a.size)
    r = identify_curve(Curve("tilt", f, a, 0.02, t=t),
                       FitOptions(model="hertz", tip_radius=5e-6, baseline="offset"))
    assert not r.ok and "no contact" in r.status


@pytest.mark.parametrize("model, law, true", [
    ("spring", lambda d: 50.0 * np.maximum(d, 0), 50.0),
    ("hertz", lambda d: hertz_force(d, 2e9, 20e-9), 2e9),
])
def test_a_sample_much_stiffer_than_the_lever_is_not_flattened_by_the_force_noise(model, law,
                                                                                   true):
    # a 1.4 N/m lever on a sample of about 50 N/m: 10 nm of indentation against
    # 0.35 nm of tip-position noise (the force noise over k). A fit of the force
    # against the tip position loses 1 % (spring) to 5 % (Hertz) to it; the fit
    # with the lever in series must be unbiased, its uncertainties covering
    errs, z = [], []
    for seed in range(30):
        a, f, x0, _ = curve(law=law, k=1.4, travel=1e-6, n_app=3000, n_ret=0, noise=5e-10,
                            offset=0.0, drift=0.0, rate=1e5, seed=seed)
        c = Curve(source="stiff", force=f, advance=a, t=np.arange(a.size) / 1e5,
                  stiffness=1.4)
        r = identify_curve(c, FitOptions(model=model, tip_radius=20e-9, baseline="offset",
                                         contact_weight=0.0))
        key = "stiffness" if model == "spring" else "reduced_modulus"
        errs.append(r.values[key] / true - 1)
        z.append((r.values[key] - true) / r.uncertainties[key])
    errs, z = np.array(errs), np.abs(np.array(z))
    assert abs(errs.mean()) < 3 * errs.std() / math.sqrt(errs.size) + 1e-4, errs.mean()
    assert abs(errs.mean()) < 0.005
    assert np.mean(z < 2) >= 0.8, z

