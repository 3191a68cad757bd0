"""The double-precision C step agrees with the Python streaming estimator
(``update`` per sample) within 1e-12 of full scale, on records with NaN
dropouts and a clipped (saturated) voltage, for every causal estimator and
both base inputs, on the preset and on another cantilever; the static force
read back from the exact static voltage is the force (an independent
reference); single precision states its error."""

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.beam.static import slope_difference_per_force
from piezocantilever.export import ExportError, design_estimator
from piezocantilever.export.vectors import estimator_record
from piezocantilever.readout.piezoresistor import voltage_per_slope

N = 1500  # samples of the test record: the dropouts and the pulse fall inside


@pytest.mark.parametrize("base", ["position", "acceleration"])
@pytest.mark.parametrize("name", ["kalman", "inverse", "lpm", "observer"])
def test_double_precision_agrees_with_the_streaming_estimator(est_design, run_c, rel_error,
                                                              name, base):
    d = est_design(name, base)
    cols = estimator_record(d, n=N)
    v = cols["voltage_v"]
    b = cols[list(cols)[2]]
    # the record exercises a voltage dropout, a base dropout and a clipped voltage
    assert np.isnan(v).sum() >= 10 and np.isnan(b).sum() >= 3
    vmax = np.nanmax(np.abs(v))
    assert np.sum(np.abs(v) == vmax) > 10
    ref = cols["force_estimate_n"]
    out = run_c(d, cols)[:, 0]
    assert rel_error(out, ref) <= 1e-12
    # and the reference is the Python object's own streaming output
    est = d.estimator_object
    est.reset()
    again = np.array([est.update(x, y) for x, y in zip(v, b)])
    est.reset()
    np.testing.assert_array_equal(again, ref)


def _other_sensor():
    # a heavier tip (30 % of the beam mass) and a resistor off the root
    s = presets.prc400()
    s = s.with_cantilever(tip_mass=0.3 * s.beam_mass)
    return s.with_piezoresistor(start=40e-6, end=160e-6)


OTHER = _other_sensor()


@pytest.mark.parametrize("name", ["kalman", "inverse", "observer"])
def test_agreement_on_another_cantilever(est_design, run_c, rel_error, name):
    d = est_design(name, "position", sensor=OTHER)
    cols = estimator_record(d, n=N)
    assert rel_error(run_c(d, cols)[:, 0], cols["force_estimate_n"]) <= 1e-12


def test_dense_realisation_agrees_too(run_c, rel_error):
    # an estimator whose modal form is refused runs dense (in Python and in C)
    d0 = design_estimator(presets.prc400(), estimator="inverse", rate_hz=100e3)
    est = d0.estimator_object
    # what the estimator runs when its modal form is refused: the dense recursion
    from piezocantilever.kernels import filters
    f = est.discrete_filter()
    est._rec, est._T = filters.build(f.Ad, f.Bd, f.C, f.D, form="dense")
    from piezocantilever.export.realization import linear_parts
    form, consts, _, _ = linear_parts(est)
    assert form == "dense" and {c.name for c in consts} >= {"A", "B", "C", "D"}
    import dataclasses
    d = dataclasses.replace(d0, form="dense", constants=(d0.constants[0], *consts))
    cols = estimator_record(d, n=N)
    assert rel_error(run_c(d, cols)[:, 0], cols["force_estimate_n"]) <= 1e-12


@pytest.mark.parametrize("name", ["kalman", "inverse"])
def test_static_force_from_the_exact_static_voltage(est_design, run_c, name):
    # beam theory: V = C_pz (g'(L2) - g'(L1)) f (docs/theory.md sections 3-4); a held
    # 100 nN gives that voltage, and the exported step reads the force back
    s = presets.prc400()
    f = 100e-9
    volts = voltage_per_slope(s) * slope_difference_per_force(s) * f
    d = est_design(name, "position")
    n = 3000
    cols = {"voltage_v": np.full(n, volts), "base_position_m": np.zeros(n)}
    out = run_c(d, cols)[:, 0]
    assert out[-1] == pytest.approx(f, rel=1e-6)


def test_single_precision_states_its_error(est_design, run_c, rel_error):
    d = est_design("kalman", "position")
    cols = estimator_record(d, n=N)
    ref = cols["force_estimate_n"]
    err = rel_error(run_c(d, cols, precision="single")[:, 0], ref)
    sp = d.info["single_precision"]
    # float32 is not exact, and the stated expected error bounds what it does
    assert 1e-9 < err <= sp["expected_relative_error"]
    assert sp["enough"] and "suffices" in sp["message"]


def test_single_precision_warns_near_the_unit_circle():
    # a pole at 1 - |p| ~ 2 pi f_c dt: a very slow band limit puts it next to the unit
    # circle, where float32 cannot hold the filter
    from piezocantilever.export.precision import single_precision_criterion
    p = 1 - 1e-5
    A = np.array([[p]])
    sp = single_precision_criterion([("slow pole", A, np.array([[1 - p]]), np.array([1.0]),
                                      np.array([0.0]))])
    assert not sp["enough"] and "not enough" in sp["message"]
    assert sp["margin"] == pytest.approx(1e-5)
    fast = single_precision_criterion([("fast pole", np.array([[0.5]]), np.array([[0.5]]),
                                        np.array([1.0]), np.array([0.0]))])
    assert fast["enough"] and fast["expected_relative_error"] < 1e-6


def test_offline_is_refused_with_the_reason():
    with pytest.raises(ExportError, match="non-causally"):
        design_estimator(presets.prc400(), estimator="offline")
    with pytest.raises(ExportError, match="unknown"):
        design_estimator(presets.prc400(), estimator="magic")
