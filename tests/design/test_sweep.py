"""The vectorised design sweep against the exact PDE response (its static
value and its poles), literature values of the zero, the exact PDE zero found
independently on the real axis, and itself run in pieces or on Dask."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from piezocantilever import presets
from piezocantilever.beam.exact import exact_response, exact_transfer
from piezocantilever.cli.main import main
from piezocantilever.design.rhp_zero import _scan, rhp_zero_kappa
from piezocantilever.design.sweep import evaluate, sweep
from piezocantilever.errors import ParameterError, ResourceError
from piezocantilever.models import dpm, exact_frequency_response
from piezocantilever.parameters import SWEEP_FIELDS

BASE = presets.prc400()
L = BASE.cantilever.length


def _columns(path) -> dict:
    """A CSV the command wrote, as pandas reads it: column -> array."""
    import pandas as pd
    return {k: v.to_numpy() for k, v in pd.read_csv(path).items()}


# a handful of designs that differ in every respect the sweep can change
DESIGNS = {
    "thickness": np.array([2.0e-6, 3.5e-6, 5.0e-6, 3.0e-6, 4.2e-6]),
    "width": np.array([50e-6, 30e-6, 80e-6, 45e-6, 60e-6]),
    "length": np.array([400e-6, 250e-6, 600e-6, 350e-6, 500e-6]),
    "start": np.array([0.0, 10e-6, 0.0, 30e-6, 5e-6]),
    "end": np.array([133.33e-6, 100e-6, 120e-6, 200e-6, 450e-6]),
    "tip_mass": np.array([0.0, 5e-12, 2e-11, 0.0, 1e-11]),
    "youngs_modulus": np.array([169e9, 130e9, 169e9, 150e9, 160e9]),
    "poisson_ratio": np.array([0.064, 0.28, 0.064, 0.2, 0.1]),
}


def _sensor(d):
    """The core's Sensor of design d (offset following thickness as h/2)."""
    p = {k: float(v[d]) for k, v in DESIGNS.items()}
    s = BASE.with_cantilever(length=p["length"], width=p["width"], thickness=p["thickness"],
                             tip_mass=p["tip_mass"])
    s = s.with_material(youngs_modulus=p["youngs_modulus"], poisson_ratio=p["poisson_ratio"])
    return s.with_piezoresistor(start=p["start"], end=p["end"], offset=p["thickness"] / 2)


@pytest.fixture(scope="module")
def result():
    return evaluate(BASE, DESIGNS, n_modes=4)


@pytest.mark.parametrize("d", range(5))
def test_stiffness_sensitivity_and_modes_against_the_exact_pde(result, d):
    s = _sensor(d)
    # the exact PDE at f = 0 (its own power series, docs/theory.md section 9)
    exact = exact_response(s, [0.0])
    assert result.stiffness[d] == pytest.approx(1 / exact.tip_f[0].real, rel=1e-10)
    assert result.sensitivity[d] == pytest.approx(
        exact_frequency_response(s, [0.0])[0].real, rel=1e-10)
    # each natural frequency is a pole of the undamped tip receptance: its
    # real part changes sign through infinity there
    for f in result.frequencies_hz[d]:
        g = exact_response(s, [f * (1 - 1e-7), f * (1 + 1e-7)]).tip_f.real
        assert g[0] * g[1] < 0 and min(abs(g)) * s.stiffness > 1e3
    assert result.tip_mass_ratio[d] == pytest.approx(
        s.cantilever.tip_mass / (s.material.density * s.cantilever.width
                                 * s.cantilever.thickness * s.cantilever.length), rel=1e-13)


def test_plate_stress_and_bridge_follow_the_readout():
    s = BASE.with_piezoresistor(stress_state="plate", geometric_term=False).with_bridge(
        active_arms=4)
    r = evaluate(s, {"bias": np.array([1.0, 3.0]), "gain": np.array([1.0, 10.0])})
    for d, (vb, g) in enumerate([(1.0, 1.0), (3.0, 10.0)]):
        sd = s.with_bridge(bias=vb, gain=g)
        assert r.sensitivity[d] == pytest.approx(
            exact_frequency_response(sd, [0.0])[0].real, rel=1e-10)


@pytest.mark.parametrize("end,expected", [(L / 3, 6.08), (0.2 * L, 4.22)])
def test_rhp_zero_literature_values(end, expected):
    """docs/theory.md section 6: +6.08 omega_1 for [0, L/3], +4.22 omega_1 for [0, 0.2 L]."""
    r = evaluate(BASE, {"end": np.array([end])})
    assert r.rhp_zero_ratio[0] == pytest.approx(expected, abs=0.005)


def _exact_zero(s):
    """First sign change of the exact PDE slope response on the real s axis."""
    scale = s.frequency_scale
    g = lambda sig: exact_transfer(s, [sig * scale]).slope_f[0].real  # noqa: E731
    grid = np.linspace(0.2, 200.0, 1000)
    vals = np.array([g(v) for v in grid])
    i = np.nonzero(np.sign(vals[1:]) != np.sign(vals[:-1]))[0]
    return brentq(g, grid[i[0]], grid[i[0] + 1], xtol=1e-13) * scale


@pytest.mark.parametrize("start,end,tip_mass", [
    (0.0, L / 3, 0.0), (0.0, 0.2 * L, 2e-11), (20e-6, 150e-6, 0.0),
    (0.0, 0.5 * L, 5e-11), (40e-6, 300e-6, 1e-11)])
def test_rhp_zero_equals_exact_pde_zero(start, end, tip_mass):
    s = BASE.with_piezoresistor(start=start, end=end).with_cantilever(tip_mass=tip_mass)
    r = evaluate(BASE, {"start": np.array([start]), "end": np.array([end]),
                        "tip_mass": np.array([tip_mass])})
    assert r.rhp_zero[0] == pytest.approx(_exact_zero(s), rel=1e-8)
    assert r.rhp_zero_ratio[0] == pytest.approx(
        r.rhp_zero[0] / dpm(s, 1).modes.omega[0], rel=1e-12)


def test_dpm_zero_converges_to_the_exact_zero():
    """The undamped static-correction DPM-n has a real RHP zero that
    converges to the PDE's as n grows."""
    s = BASE.with_damping(1e9)
    r = evaluate(s, {"thickness": np.array([3.5e-6])})
    errors = []
    for n in (3, 6, 12):
        z = dpm(s, n, form="static-correction").zeros()
        real_rhp = z[(np.abs(z.imag) < 1e-6 * np.abs(z)) & (z.real > 0)].real
        errors.append(abs(np.min(real_rhp) / r.rhp_zero[0] - 1))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-5


def test_bracketed_path_agrees_with_full_scan():
    rng = np.random.default_rng(7)
    x2 = rng.uniform(0.02, 0.98, 300)
    x1 = x2 * rng.uniform(0.0, 0.95, 300)
    fast = rhp_zero_kappa(x1, x2)
    slow = _scan(x1, x2, np.minimum(2 * math.pi / (1 - x2), 300.0))
    np.testing.assert_allclose(fast, slow, rtol=1e-12)


def test_grid_layout_and_offset_follows_thickness():
    r = sweep(BASE, vary={"thickness": [2e-6, 3e-6, 4e-6], "end": [60e-6, 90e-6]})
    assert r.shape == (3, 2) and r.n_designs == 6
    np.testing.assert_array_equal(r.grid("thickness")[:, 0], [2e-6, 3e-6, 4e-6])
    np.testing.assert_array_equal(r.grid("end")[0], [60e-6, 90e-6])
    s = BASE.with_cantilever(thickness=4e-6).with_piezoresistor(end=90e-6, offset=2e-6)
    assert r.grid("sensitivity")[2, 1] == pytest.approx(
        exact_frequency_response(s, [0.0])[0].real, rel=1e-10)
    cols = r.columns()
    assert list(cols)[:3] == ["thickness", "end", "stiffness"]
    assert all(v.shape == (6,) for v in cols.values())


def _random_designs(n, seed=3):
    rng = np.random.default_rng(seed)
    return {"thickness": rng.uniform(2e-6, 5e-6, n), "end": rng.uniform(50e-6, 390e-6, n),
            "start": rng.uniform(0, 40e-6, n), "tip_mass": rng.uniform(0, 1e-10, n)}


def _same(a, b):
    for q in ("stiffness", "frequencies_hz", "sensitivity", "rhp_zero",
              "rhp_zero_ratio", "tip_mass_ratio"):
        np.testing.assert_allclose(getattr(a, q), getattr(b, q), rtol=1e-13, atol=0)


def test_pieces_give_the_same_numbers():
    v = _random_designs(5000)
    whole = sweep(BASE, vary=v, grid=False, chunk_size=10**9)
    _same(whole, sweep(BASE, vary=v, grid=False, chunk_size=333))


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_numbers(monkeypatch, tmp_path):
    distributed = pytest.importorskip("distributed")
    import os
    src = os.path.dirname(os.path.dirname(os.path.abspath(
        __import__("piezocantilever").__file__)))
    monkeypatch.setenv("PYTHONPATH", src + os.pathsep + os.environ.get("PYTHONPATH", ""))
    v = _random_designs(3000)
    local = sweep(BASE, vary=v, grid=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote = sweep(BASE, vary=v, grid=False, chunk_size=700,
                       scheduler=cluster.scheduler_address)
        with distributed.Client(cluster) as client:
            via_client = sweep(BASE, vary=v, grid=False, chunk_size=1000, scheduler=client)
        out_local, out_dask = tmp_path / "local.csv", tmp_path / "dask.csv"
        grid = ["--vary", "thickness=2um:5um:7", "--vary", "end=50um:200um:5"]
        assert main(["sweep", "--preset", "prc400", *grid, "--out", str(out_local)]) == 0
        assert main(["sweep", "--preset", "prc400", *grid, "--out", str(out_dask),
                     "--scheduler", cluster.scheduler_address, "--chunk", "4"]) == 0
    _same(local, remote)
    _same(local, via_client)
    a, b = _columns(out_local), _columns(out_dask)
    for name in a:
        np.testing.assert_allclose(a[name], b[name], rtol=1e-11)  # CSV keeps 12 digits


@pytest.mark.parametrize("vary,kw,match", [
    ({"colour": [1.0]}, {}, "cannot vary 'colour'"),
    ({}, {}, "nothing to vary"),
    ({"end": [500e-6]}, {}, "design 0 \\(end = 0.0005 m\\).*lies beyond the beam length"),
    ({"thickness": [3e-6, -1e-6]}, {}, "design 1 .*thickness.*must be positive"),
    ({"poisson_ratio": [0.7]}, {}, "poisson_ratio = 0.7 lies outside"),
    ({"offset": [5e-6]}, {}, "offset.*lies outside the beam"),
    ({"end": [1e-4, np.nan]}, {}, "values of 'end' hold a non-finite number"),
    ({"end": [1e-4, 2e-4], "start": [0.0]}, {"grid": False}, "one common length"),
    ({"end": [1e-4]}, {"n_modes": 0}, "number of modes = 0"),
    ({"end": [1e-4]}, {"scheduler": ""}, "must be an address"),
    ({"end": [1e-4]}, {"scheduler": "tcp://127.0.0.1:1"}, "cannot reach the Dask scheduler"),
])
def test_bad_sweeps(vary, kw, match, monkeypatch):
    monkeypatch.setattr("piezocantilever.cluster.CONNECT_TIMEOUT", "1s")
    with pytest.raises(ParameterError, match=match):
        sweep(BASE, vary=vary, **kw)


def test_every_parameter_is_a_sensor_field():
    for name, (record, _) in SWEEP_FIELDS.items():
        assert hasattr(getattr(BASE, record), name), name


@pytest.mark.parametrize("vary,kw,error,match", [
    ({"thickness": [3e-6, 1e300]}, {}, ParameterError, "design 1 .*overflow"),
    ({"tip_mass": [0.0, 1e3]}, {}, ParameterError, "design 1 .*exceeds 1e\\+12"),
    ({"end": [1e-4]}, {"n_modes": 10**9}, ResourceError, "number of modes = 1000000000"),
    ({"thickness": np.linspace(2e-6, 5e-6, 1000), "end": np.linspace(5e-5, 2e-4, 1000),
      "width": np.linspace(3e-5, 6e-5, 1000)}, {}, ResourceError, "memory"),
])
def test_sweeps_beyond_the_physics_or_the_memory_are_refused(vary, kw, error, match):
    with pytest.raises(error, match=match):
        sweep(BASE, vary=vary, **kw)


def test_vary_count_is_checked_before_allocating():
    from piezocantilever.design.sweep import parse_vary
    with pytest.raises(ResourceError, match="--vary thickness.*memory"):
        parse_vary("thickness=2um:5um:1000000000000")


def test_a_grid_is_counted_and_its_memory_checked_before_any_value_is_built(monkeypatch):
    import piezocantilever.design.sweep as sw

    def built(*args, **kw):
        raise AssertionError("a value was built before the grid was checked")

    monkeypatch.setattr(sw, "parse_vary", built)
    monkeypatch.setattr(sw, "parse_quantity", built)
    # each axis alone is small; their product of 1e10 designs is not
    with pytest.raises(ResourceError, match="--vary: a sweep of 1e\\+10 designs"):
        sw.parse_grid(["thickness=2um:5um:100000", "end=50um:200um:100000"])
    with pytest.raises(ParameterError, match="--vary end is given twice"):
        sw.parse_grid(["end=50um:60um:2", "end=70um:80um:2"])
    assert [sw.vary_count(t) for t in ("bias=1:2:7", "end=1,2,3", "gain=4")] == [7, 3, 1]


def test_a_grid_is_refused_at_the_memory_the_sweep_itself_needs(monkeypatch):
    from piezocantilever.design.sweep import parse_grid
    texts = ["thickness=2um:5um:100", "end=50um:200um:100"]
    vary = parse_grid(texts)
    # 1e4 designs of 2 axes and 3 frequencies: 8 bytes x (2 x 2 + 12 + 3 + 5) columns each
    monkeypatch.setenv("PIEZOCANTILEVER_MAX_MEMORY", str(8 * 10 ** 4 * 24))
    parse_grid(texts)
    sweep(BASE, vary=vary)
    monkeypatch.setenv("PIEZOCANTILEVER_MAX_MEMORY", str(8 * 10 ** 4 * 24 - 1))
    for run in (lambda: parse_grid(texts), lambda: sweep(BASE, vary=vary)):
        with pytest.raises(ResourceError, match="a sweep of 1e\\+04 designs"):
            run()


def test_cli_sweep_writes_csv_and_heat_map(tmp_path, capsys):
    out, png = tmp_path / "sweep.csv", tmp_path / "heat.png"
    code = main(["sweep", "--preset", "prc400", "--vary", "thickness=2um:5um:4",
                 "--vary", "end=50um:200um:3", "--out", str(out), "--plot", str(png),
                 "--quantity", "rhp_zero_ratio", "--json"])
    assert code == 0
    cols = _columns(out)
    assert len(cols["thickness_m"]) == 12
    np.testing.assert_allclose(np.unique(cols["thickness_m"]), [2e-6, 3e-6, 4e-6, 5e-6])
    s = BASE.with_cantilever(thickness=5e-6).with_piezoresistor(end=200e-6, offset=2.5e-6)
    assert cols["stiffness_n_per_m"][-1] == pytest.approx(s.stiffness, rel=1e-10)
    assert png.stat().st_size > 1000
    import json
    summary = json.loads(capsys.readouterr().out)
    assert summary["designs"] == 12


@pytest.mark.parametrize("args,match", [
    (["--vary", "thickness"], "must read NAME=SPEC"),
    (["--vary", "colour=1:2:3"], "cannot vary 'colour'"),
    (["--vary", "thickness=2um:5um"], "START:STOP:COUNT"),
    (["--vary", "thickness=2um:5um:x"], "COUNT = 'x' is not a whole number"),
    (["--vary", "thickness=2um:5um:0"], "COUNT = 0 must be >= 1"),
    (["--vary", "end=50um:60um:2", "--vary", "end=70um:80um:2"], "given twice"),
    (["--vary", "thickness=2 Pa:5um:3"], "dimension"),
    (["--vary", "end=100um:500um:3"], "lies beyond the beam length"),
    (["--vary", "end=100um,120um", "--plot", "x.png", "--quantity", "colour"],
     "quantity 'colour' is not one of"),
])
def test_cli_bad_input_exits_2(tmp_path, capsys, args, match):
    out = tmp_path / "s.csv"
    code = main(["sweep", "--preset", "prc400", *args, "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err
    assert "piezocantilever sweep: error:" in err and match in err
    assert "Traceback" not in err
    assert not out.exists()


_SPEC_PARTS = st.one_of(st.text(max_size=12), st.sampled_from(
    ["2um", "5 um", "1e300", "-3", "nan", "1e-7 m", "3 Pa", "0", "10", "x", "", " ",
     "1000000000000000000000", "4.5"]))


@given(name=st.one_of(st.sampled_from(sorted(SWEEP_FIELDS)), st.text(max_size=8)),
       parts=st.lists(_SPEC_PARTS, min_size=0, max_size=4),
       sep=st.sampled_from([":", ",", "=", ";"]))
@settings(max_examples=300, deadline=None)
def test_any_vary_spec_gives_values_or_one_line_error(name, parts, sep):
    from piezocantilever.design.sweep import parse_vary
    from piezocantilever.errors import PiezocantileverError
    text = f"{name}={sep.join(parts)}"
    try:
        got, values = parse_vary(text)
    except PiezocantileverError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    assert got == name.strip() and values.ndim == 1 and values.size >= 1
    assert np.all(np.isfinite(values))
