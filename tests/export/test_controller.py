"""The exported controller against the closed loop's own recorded signals
(including amplifier saturation and sensor dropouts), and software in the
loop: the Python loop with the C step in place of its controller."""

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.control import Faults, Numerics, Spring, simulate_loop
from piezocantilever.export import ExportError, design_controller, export
from piezocantilever.export.sil import ExportedController, run_sil
from piezocantilever.export.vectors import TestTrajectory, columns_from_loop, controller_record

N = 3000


@pytest.mark.parametrize("controller", ["mrcpe", "pi"])
def test_controller_agrees_with_the_loop_record(ctrl_design, run_c, rel_error, controller):
    d = ctrl_design(controller)
    cols, res = controller_record(d, n=N)
    # the record saturates the amplifier and drops both sensors
    assert res.events["voltage_limit_steps"] > 0
    assert np.isclose(np.max(cols["stage_command_v"]), d.constant("U_HI").value)
    assert res.events["voltage_dropouts"] > 0 and res.events["position_dropouts"] > 0
    assert np.isnan(cols["voltage_v"]).sum() == res.events["voltage_dropouts"]
    out = run_c(d, cols)
    assert rel_error(out[:, 0], cols["force_estimate_n"]) <= 1e-12
    assert rel_error(out[:, 1], cols["stage_command_v"]) <= 1e-12


@pytest.mark.parametrize("sensor", ["voltage", "position"])
def test_each_kind_of_dropout_is_handled_as_in_the_loop(ctrl_design, run_c, rel_error, sensor):
    # a missing voltage runs the Kalman prediction step; a missing position is held
    d = ctrl_design("mrcpe")
    T = 0.02
    traj = TestTrajectory(T)
    res = simulate_loop(d.sensor, trajectory=traj, duration=T, seed=5,
                        faults=Faults(dropouts=((0.005, 0.0052), (0.013, 0.01305)),
                                      dropout_sensor=sensor), **d.loop)
    d.estimator_object.reset()
    cols = columns_from_loop(res, traj, dropout_sensor=sensor)
    key = "voltage_v" if sensor == "voltage" else "stage_position_m"
    assert np.isnan(cols[key]).sum() == 25
    out = run_c(d, cols)
    assert rel_error(out[:, 0], cols["force_estimate_n"]) <= 1e-12
    assert rel_error(out[:, 1], cols["stage_command_v"]) <= 1e-12


@pytest.mark.parametrize("estimator", ["observer", "lpm"])
def test_controller_with_other_estimators(ctrl_design, run_c, rel_error, estimator):
    d = ctrl_design("mrcpe", estimator)
    cols, res = controller_record(d, n=1500)
    assert res.info["engine"] == ("python" if estimator == "observer" else "compiled")
    out = run_c(d, cols)
    assert rel_error(out[:, 0], cols["force_estimate_n"]) <= 1e-12
    assert rel_error(out[:, 1], cols["stage_command_v"]) <= 1e-12


def test_single_precision_controller_states_its_error(ctrl_design, run_c, rel_error):
    d = ctrl_design("mrcpe")
    cols, _ = controller_record(d, n=N)
    out = run_c(d, cols, precision="single")
    err_f = rel_error(out[:, 0], cols["force_estimate_n"])
    err_u = rel_error(out[:, 1], cols["stage_command_v"])
    assert 0 < err_f < 1e-4 and 0 < err_u < 1e-3


def test_software_in_the_loop_reproduces_the_rms_error(cc, ctrl_design, tmp_path):
    d = ctrl_design("mrcpe")
    r = export(d, out=tmp_path / "loop", name="pc_loop", n_samples=500)
    traj = "sine:100e-9:10:150e-9"
    sil = run_sil(d, r.out, trajectory=traj, duration=0.03, metrics_start=0.01)
    py = sil["python"]
    assert py["rms_error_relative"] < 0.05  # the loop tracks
    assert abs(sil["rms_error_ratio"] - 1) < 0.01
    a, b = sil["results"]
    assert b.info["external_controller"] and not a.info["external_controller"]
    assert b.events["voltage_dropouts"] == a.events["voltage_dropouts"]


def test_exported_controller_reads_its_state_and_refuses_an_estimator(cc, ctrl_design,
                                                                      est_design, tmp_path):
    d = ctrl_design("pi")
    r = export(d, out=tmp_path / "pi", name="pc_pi", n_samples=300)
    c = ExportedController(r.out)
    try:
        st = c.state
        assert st["u"] == pytest.approx(2e-6 / 0.1e-6)  # the initial command g_s^-1 z_s0
        u, f = c(np.nan, np.nan, 0.0, 0.0, 0.0)
        assert c.state["v_missing"] == 1 and c.state["a_missing"] == 1
        assert np.isfinite(u) and np.isfinite(f)
        c.reset(3e-6)
        assert c.state["base_ref"] == 3e-6 and c.state["integ"] == pytest.approx(30.0)
    finally:
        c.close()
    e = export(est_design("lpm"), out=tmp_path / "est", name="pc_est", n_samples=300)
    with pytest.raises(ExportError, match="estimator export"):
        ExportedController(e.out)


def test_the_loop_refuses_a_compiled_engine_with_an_external_step():
    from piezocantilever.control import LoopError
    with pytest.raises(LoopError, match="python engine"):
        simulate_loop(presets.prc400(), sample=Spring(5.0), trajectory="step:1e-7",
                      duration=0.001, numerics=Numerics(engine="compiled"),
                      controller_step=lambda *a: (20.0, 0.0))


def test_controller_refusals():
    s = presets.prc400()
    with pytest.raises(ExportError, match="'mrcpe' or 'pi'"):
        design_controller(s, controller="pid", sample=Spring(5.0))
    with pytest.raises(ExportError, match="Sample"):
        design_controller(s, controller="pi", sample="spring:5")
    with pytest.raises(ExportError, match="reach"):
        design_controller(s, controller="pi", sample=Spring(5.0), surface_position=50e-6)
    with pytest.raises(ExportError, match="non-causally"):
        design_controller(s, controller="pi", sample=Spring(5.0), estimator="offline")
