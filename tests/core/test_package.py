"""The package's front: every subpackage and module reachable as an attribute
of ``piezocantilever`` after a bare import, one home for each error class."""

import importlib
import pkgutil
import subprocess
import sys

import pytest

import piezocantilever
from piezocantilever import errors


def _public_submodules():
    return sorted(m.name for m in pkgutil.iter_modules(piezocantilever.__path__)
                  if not m.name.startswith("_"))


def test_every_submodule_is_an_attribute_of_a_bare_import():
    # a fresh interpreter: nothing imported before but the package itself
    names = _public_submodules()
    assert "export" in names and "characterization" in names
    code = ("import piezocantilever as p, sys\n"
            f"for n in {names!r}:\n"
            "    assert getattr(p, n).__name__ == 'piezocantilever.' + n, n\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)


def test_unknown_attribute_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        piezocantilever.nonexistent  # noqa: B018


def test_missing_dependency_is_caught_as_import_error_and_as_the_project_error():
    for base in (ImportError, errors.PiezocantileverError, ValueError):
        with pytest.raises(base):
            raise errors.MissingDependencyError("this needs the optional 'x' extra")


def test_parameter_error_has_one_home():
    # every module of the package that names ParameterError takes errors' class
    for name in _public_submodules():
        mod = importlib.import_module(f"piezocantilever.{name}")
        if hasattr(mod, "ParameterError"):
            assert mod.ParameterError is errors.ParameterError, name
    assert piezocantilever.ParameterError is errors.ParameterError
    from piezocantilever import parameters
    assert "ParameterError" not in parameters.__all__
