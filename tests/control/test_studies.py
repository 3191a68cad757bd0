"""The control and characterization studies in quick mode: their files and
the claims of the issue, measured."""

import pytest

from piezocantilever.studies import characterize, control


def _quiet(msg):
    pass


@pytest.mark.slow
def test_control_study(tmp_path):
    s = control.run(tmp_path, quick=True, progress=_quiet)
    for name in ("control_table.csv", "tracking_step.png", "tracking_ramp.png",
                 "tracking_sine.png"):
        assert (tmp_path / name).is_file()
    import pandas as pd
    table = pd.read_csv(tmp_path / "control_table.csv")
    assert len(table["rms_error_n"]) == 12
    assert set(table["controller"]) == {"mrcpe", "pi"}
    rel = s["mrcpe_kalman_relative_rms"]
    assert rel["ramp"] < 0.02 and rel["sine"] < 0.02
    assert s["mrcpe_kalman_step_settling_s"] < 0.020
    for traj in ("ramp", "sine"):
        assert s["pi_over_mrcpe_rms"][f"{traj}_kalman"] >= 3.0
    # the LPM-based loop drives the true force above the set point (LPM
    # over-predicts V/f by 20 %), the DPM-based one does not
    assert s["lpm_final_true_over_desired"]["step"] > 1.1
    dpm_step = [r for r in s["runs"] if r["trajectory"] == "step" and r["label"] == "mrcpe+kalman"]
    assert dpm_step[0]["final_true_over_desired"] == pytest.approx(1.0, abs=0.01)


@pytest.mark.slow
def test_characterization_study(tmp_path):
    s = characterize.run(tmp_path, quick=True, progress=_quiet)
    import pandas as pd
    # the table loads with plain pandas, rows named in words, units in the names
    table = pd.read_csv(tmp_path / "identification.csv")
    assert list(table["model"]) == ["spring"] * 3 + ["kelvin-voigt"] * 3 + ["hertz"] * 3
    assert table["sample"].str.startswith(tuple(characterize.MODELS)).all()
    assert {"stiffness_true_n_per_m", "reduced_modulus_identified_pa",
            "damping_sd_n_s_per_m"} <= set(table.columns)
    for name in table["figure"]:
        assert name == "none" or (tmp_path / name).is_file()
    # a showcase of clean fits: every record identified without a quality
    # flag, the static ones approached from off the surface, so that their
    # fits hold an out-of-contact baseline (not a record starting in contact)
    for r in s["samples"]:
        assert r["quality"]["flags"] == [] and r["quality"]["score"] == 1.0, \
            (r["label"], r["quality"])
        if r["model"] != "kelvin-voigt":
            assert r["quality"]["n_baseline"] >= 100, (r["label"], r["quality"])
    assert s["lowest_quality_score"] == 1.0
    # against the simulated samples' own parameters: within 1 % and three
    # standard errors (spring and Hertz, up to 14 times as stiff as the lever)
    for r in s["samples"]:
        if r["model"] == "kelvin-voigt":
            continue
        for name, err in r["relative_errors"].items():
            sd = r["uncertainties"][name] / r["truth"][name]
            assert abs(err) < 0.01 and abs(err) < 3 * sd, (r["label"], name, err, sd)
    # Kelvin-Voigt: within 2 % (k) and 10 % (c) from 0.5 to 50 N/m (at 50 N/m the
    # 3 nm indentation is 3 % of the tip deflection, which magnifies any error
    # in the modelled deflection 30 times)
    kv = [r for r in s["samples"] if r["model"] == "kelvin-voigt"]
    for r in kv:
        assert abs(r["relative_errors"]["stiffness"]) < 0.02
        assert abs(r["relative_errors"]["damping"]) < 0.10
