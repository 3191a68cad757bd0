"""Controller design: the PI tuning against the classical integral-control
bound, the MRC-PE design against its own linearised loop."""

import math

import numpy as np
import pytest

from piezocantilever.control import (MRCPE, PI, ForceReference, ObserverGains, Stage,
                                     design_mrcpe, tune_pi)
from piezocantilever.control.controllers import SlowDesignWarning, mrcpe_linear_loop
from piezocantilever.errors import ParameterError

STAGE = Stage()


def test_pi_tuning_reaches_the_integral_control_bound():
    # For G = g w^2 / (s^2 + 2 z w s + w^2) under pure integral control ki/s,
    # the loop crosses -180 deg at w with |L| = ki g / (2 z w): a 6 dB gain
    # margin gives ki g = z w (Fleming and Leang, Design, Modeling and
    # Control of Nanopositioning Systems, 2014, ch. 7). Sampling and the
    # one-sample delay move it a little.
    pi = tune_pi(STAGE, dt=1e-5)
    bound = STAGE.damping_ratio * STAGE.omega / STAGE.gain
    assert pi.ki == pytest.approx(bound, rel=0.1)
    assert pi.kp * STAGE.gain < 0.1  # integral-dominated, as for a lightly damped stage


def test_mrcpe_design_is_stable_and_rejects_drive_disturbances():
    dt = 1e-5
    c = design_mrcpe(STAGE, dt=dt)
    M, Bn, Bd = mrcpe_linear_loop(STAGE, c, dt=dt)
    assert np.max(np.abs(np.linalg.eigvals(M))) < 0.98
    # static rejection of a drive disturbance: the incremental law has an
    # integrator, so a constant disturbance leaves no position error
    x = np.linalg.solve(np.eye(7) - M, Bd)
    assert abs(x[0]) < 1e-9 * 1.0
    # at 10 Hz: far better than the tuned PI's |S| ~ w / (ki g)
    z = np.exp(2j * math.pi * 10 * dt)
    rej = abs(np.linalg.solve(z * np.eye(7) - M, Bd)[0])
    pi = tune_pi(STAGE, dt=dt)
    assert rej < 0.1 * (2 * math.pi * 10) / (pi.ki * STAGE.gain)


@pytest.mark.slow
def test_mrcpe_at_10_khz_is_stable_but_slow_and_says_so():
    with pytest.warns(SlowDesignWarning, match="time constant"):
        c = design_mrcpe(STAGE, dt=1e-4)
    M, _, _ = mrcpe_linear_loop(STAGE, c, dt=1e-4)
    rho = np.max(np.abs(np.linalg.eigvals(M)))
    assert 0.98 <= rho < 0.995


@pytest.mark.slow
def test_mrcpe_design_refuses_an_impossible_rate():
    with pytest.raises(ParameterError, match="sample faster"):
        design_mrcpe(Stage(resonance_hz=50e3), dt=1e-4)  # resonance above Nyquist


def test_observer_gains_from_bandwidth():
    g = ObserverGains.from_bandwidth(1e4, 2.0)
    assert (g.k0, g.k1, g.k2) == (2e4, 2.0, 1e8)


@pytest.mark.parametrize("make, match", [
    (lambda: MRCPE(slope=-1, gain=1, boundary=1, position_observer=ObserverGains(1, 0, 1),
                   velocity_observer=ObserverGains(1, 0, 1)), "slope"),
    (lambda: MRCPE(slope=1, gain=1, boundary=0, position_observer=ObserverGains(1, 0, 1),
                   velocity_observer=ObserverGains(1, 0, 1)), "boundary"),
    (lambda: PI(kp=-1.0, ki=1.0), "kp"),
    (lambda: PI(kp=0.0, ki=0.0), "ki"),
    (lambda: ObserverGains(k0=1.0, k1=-1.0, k2=1.0), "k1"),
    (lambda: ForceReference(assumed_stiffness=0.0), "assumed_stiffness"),
    (lambda: ForceReference(assumed_stiffness=1.0, integral_rate=-1.0), "integral_rate"),
])
def test_controller_parameters_rejected(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


def test_sampled_stage_matches_scipy_cont2discrete():
    # the stage's ZOH sample (LinearModel.discretize) against scipy's own zoh
    # discretisation of the same state space, evaluated on the unit circle.
    # (python-control's c2d of the transfer function, which tune_pi used before,
    # is 3e-6 off here: it goes through the polynomial coefficients,
    # docs/theory.md section 10.7.)
    import scipy.signal

    from piezocantilever.control.controllers import _stage_frequency_response
    stage = Stage()
    dt = 1e-5
    w0, z = stage.omega, stage.damping_ratio
    A = np.array([[0.0, 1.0], [-w0 ** 2, -2 * z * w0]])
    B = np.array([[0.0], [w0 ** 2 * stage.gain]])
    Ad, Bd, Cd, _, _ = scipy.signal.cont2discrete((A, B, np.array([[1.0, 0.0]]),
                                                   np.zeros((1, 1))), dt, method="zoh")
    w = np.geomspace(10.0, 0.99 * np.pi / dt, 300)
    ref = np.array([(Cd @ np.linalg.solve(q * np.eye(2) - Ad, Bd))[0, 0]
                    for q in np.exp(1j * w * dt)])
    np.testing.assert_allclose(_stage_frequency_response(stage, dt, w), ref, rtol=1e-12)


@pytest.mark.parametrize("dt", [1e-5, 1e-6, 1e-7])
def test_mrcpe_design_meets_its_noise_bound_at_fast_rates_without_ill_conditioning(dt):
    # the design's rms position noise gain, summed here explicitly from the
    # loop's impulse response, is within the bound the design asks
    # (max_noise_gain = 1); at fast rates the states' scales differ by
    # powers of 1/dt, and the design must not lean on an ill-conditioned solve
    import math
    import warnings

    import scipy.linalg

    from piezocantilever.control.controllers import design_mrcpe, mrcpe_linear_loop
    from piezocantilever.control.stage import p753_like
    stage = p753_like()
    with warnings.catch_warnings():
        warnings.simplefilter("error", scipy.linalg.LinAlgWarning)
        c = design_mrcpe(stage, dt=dt)
    M, Bn, _ = mrcpe_linear_loop(stage, c, dt=dt)
    x, total = Bn.copy(), 0.0
    for _ in range(200000):
        total += x[0] ** 2
        x = M @ x
        if np.max(np.abs(x)) < 1e-30:
            break
    assert math.sqrt(total) <= 1.0
