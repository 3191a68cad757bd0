"""Shared pieces of the export tests: the compiler check, cached designs, and
a helper that compiles a design's C step and replays inputs through it."""

import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest

from piezocantilever import presets
from piezocantilever.control import Spring
from piezocantilever.export import design_controller, design_estimator, generate
from piezocantilever.export.c_code import state_members
from piezocantilever.export.manifest import step_columns
from piezocantilever.export.c_host import build_replay, check_state_size, run_replay, \
    state_structure

HAS_CC = shutil.which("cc") is not None
SENSOR = presets.prc400()


@pytest.fixture
def cc():
    """Skip (with the reason) on a machine without the C compiler."""
    if not HAS_CC:
        pytest.skip("no C compiler 'cc' on this machine: the generated C cannot be compiled "
                    "and run here")
    return shutil.which("cc")


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


_DESIGNS = {}


def _estimator_design(name, base_input="position", sensor=SENSOR, **options):
    """A cached estimator design (the estimator's state is reset on every use)."""
    key = ("est", name, base_input, id(sensor), tuple(sorted(options.items())))
    if key not in _DESIGNS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _DESIGNS[key] = design_estimator(sensor, estimator=name, base_input=base_input,
                                             rate_hz=100e3, **options)
    return _DESIGNS[key]


def _controller_design(controller, estimator="kalman"):
    key = ("ctrl", controller, estimator)
    if key not in _DESIGNS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _DESIGNS[key] = design_controller(SENSOR, controller=controller,
                                              sample=Spring(5.0), estimator=estimator,
                                              rate_hz=100e3)
    return _DESIGNS[key]


def _run_c(design, cols, tmp_path, *, precision="double", name="pc_test", extra_flags=()):
    """Compile ``design`` (strict flags) and replay the input columns of
    ``cols`` through its step from the initial state: (n, n_out) outputs."""
    src = generate(design, name=name, precision=precision)
    d = Path(tempfile.mkdtemp(prefix=f"{name}_{precision}_", dir=tmp_path))
    (d / f"{name}.h").write_text(src.header)
    (d / f"{name}.c").write_text(src.source)
    ins, outs = step_columns(design.kind, design.base_input)
    man = {"name": name, "kind": design.kind, "precision": precision,
           "n_states": design.n_states,
           "inputs": [c for c, _ in ins], "outputs": [c for c, _ in outs],
           "state": [[n, t, c] for t, n, c, _ in state_members(design)]}
    exe = build_replay(d, d, manifest=man, extra_flags=extra_flags)
    X = np.column_stack([np.asarray(cols[c], float) for c in man["inputs"]])
    rep = run_replay(exe, X, len(man["outputs"]))
    check_state_size(man, state_structure(man), rep["state_size"])  # the mirror's size
    out = rep["outputs"]
    return out


def _rel_error(a, ref):
    """Largest |a - ref| over the full scale max |ref|."""
    ref = np.asarray(ref, float)
    return float(np.max(np.abs(np.asarray(a, float) - ref)) / np.max(np.abs(ref)))


@pytest.fixture
def est_design():
    """Factory: estimator_design(name, base_input="position", sensor=..., **options)."""
    return _estimator_design


@pytest.fixture
def ctrl_design():
    """Factory: controller_design(controller, estimator="kalman")."""
    return _controller_design


@pytest.fixture
def run_c(cc, tmp_path):
    """run_c(design, cols, precision="double", name=..., extra_flags=()) -> (n, n_out)."""
    def run(design, cols, **kw):
        return _run_c(design, cols, tmp_path, **kw)
    return run


@pytest.fixture
def rel_error():
    return _rel_error
