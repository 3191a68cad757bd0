"""The closed loop's plant as the one recursion of kernels.filters: one
compiled sub-step against scipy's exponential of the continuous stage + beam
system, advanced by a dense numpy recursion written here."""

import numpy as np
import pytest
import scipy.linalg

from piezocantilever import presets
from piezocantilever.control import Stage
from piezocantilever.kernels import filters
from piezocantilever.kernels import loop as kloop
from piezocantilever.models.plant import loop_plant, stage_and_beam

SENSOR = presets.prc400()
STAGE = Stage(hysteresis=None)
H = 1e-6


def _zoh_step(x0, v, h=H):
    """x(h) of x' = A x + B_v v with the drive v held: expm of the augmented
    continuous matrix [[A, B_v], [0, 0]] h."""
    m = stage_and_beam(SENSOR, STAGE, n_modes=4)
    N = m.A.shape[0]
    aug = np.zeros((N + 1, N + 1))
    aug[:N, :N] = m.A
    aug[:N, N] = m.B[:, 0]
    return (scipy.linalg.expm(aug * h) @ np.append(x0, v))[:N]


def _start(plant, x0, form="auto"):
    """The kernel's plant record at the physical state x0, no force."""
    rec = kloop.plant_record(plant, 1, 0.0, form=form)
    rec.recursion.x[:] = np.linalg.solve(rec.T, x0)
    return rec


def _substep(rec, *, travel, v):
    """One compiled sub-step without contact (the surface far below), as
    run_loop runs it in the record's form."""
    act = kloop.Actuator(gain=1.0, u_lo=-1.0, u_hi=1.0, travel_lo=travel[0],
                         travel_hi=travel[1], bw_alpha_g=0.0, bw_beta=0.0, bw_gamma=0.0)
    contact = kloop.Contact(law=kloop.SPRING, p0=5.0, p1=0.0)
    demand = kloop.Demand(fd=np.zeros(1), fd1=np.zeros(1), fd2=np.zeros(1),
                          zs=np.full(2, 1.0), zsd=np.zeros(2))
    counts = np.zeros(2, dtype=np.int64)
    dense = None if rec.recursion.form == filters.MODAL else True
    f, touching, _, _ = kloop.advance_plant(rec, act, contact, demand, 0, rec.recursion.x,
                                            0.0, v, False, counts, None, dense)
    assert f == 0.0 and not touching and counts[0] == 0
    return rec.T @ rec.recursion.x, counts[1]


def _moving_state(plant):
    """A state with every beam mode and the stage in motion [m, m/s]."""
    N = plant.Phi.shape[0]
    rng = np.random.default_rng(7)
    x = np.empty(N)
    n = (N - 2) // 2
    x[:n] = 1e-9 * rng.standard_normal(n)
    x[n:2 * n] = 1e-3 * rng.standard_normal(n)
    x[plant.ia] = 2e-6
    x[plant.iad] = 1e-3
    return x


def test_the_plant_runs_the_real_modal_form():
    plant = loop_plant(SENSOR, STAGE, n_modes=4, h=H)
    assert kloop.plant_record(plant, 1, 0.0).recursion.form == filters.MODAL


@pytest.mark.parametrize("form", ["auto", "dense"])
def test_one_free_substep_is_the_exact_zoh_sample(form):
    plant = loop_plant(SENSOR, STAGE, n_modes=4, h=H)
    x0 = _moving_state(plant)
    x1, hits = _substep(_start(plant, x0, form), travel=(0.0, 1.0), v=2.5e-6)
    ref = _zoh_step(x0, 2.5e-6)
    assert hits == 0
    scale = np.maximum(np.abs(x0), np.abs(ref))
    np.testing.assert_allclose(x1, ref, rtol=0, atol=1e-9 * scale.max())
    # each state to its own scale: the beam's and the stage's
    np.testing.assert_allclose(x1, ref, rtol=1e-8, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("form", ["auto", "dense"])
@pytest.mark.parametrize("side", [1, -1])
def test_a_travel_stop_clips_the_advance_and_stops_the_stage(side, form):
    plant = loop_plant(SENSOR, STAGE, n_modes=4, h=H)
    x0 = _moving_state(plant)
    x0[plant.iad] *= side  # moving toward the stop
    ref = _zoh_step(x0, x0[plant.ia])
    limit = 0.5 * (x0[plant.ia] + ref[plant.ia])  # crossed inside the sub-step
    travel = (limit, 1.0) if side < 0 else (0.0, limit)
    x1, hits = _substep(_start(plant, x0, form), travel=travel, v=x0[plant.ia])
    assert hits == 1
    ref[plant.ia] = limit  # the inelastic stop, in physical coordinates
    ref[plant.iad] = 0.0
    assert x1[plant.ia] == pytest.approx(limit, rel=1e-12)
    assert abs(x1[plant.iad]) < 1e-12 * abs(x0[plant.iad])
    beam = slice(0, plant.ia)
    np.testing.assert_allclose(x1[beam], ref[beam], rtol=1e-8,
                               atol=1e-12 * np.abs(ref[beam]).max())
