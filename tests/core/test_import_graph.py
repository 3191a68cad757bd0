"""No import cycle between the package's files or between its packages.

Every module of ``src/piezocantilever`` is parsed with :mod:`ast`; every
``import`` and ``from ... import`` counts, also those inside functions (an
import inside a function is for an optional dependency, not a way around a
cycle). ``from . import x`` is an edge to the submodule ``x`` when there is
one, otherwise to the package it names. The package graph merges files by
their first level under ``piezocantilever`` (``models``, ``readout``, ...,
and each top-level module on its own).
"""

from __future__ import annotations

from sourcegraph import cycles, describe, file_graph, imported, package_graph

# the graph builder itself, on small known graphs


def test_cycles_finds_each_component_once_and_names_its_path():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": {"e"}, "e": {"d"}, "f": {"a"}}
    assert cycles(graph) == [["a", "b", "c", "a"], ["d", "e", "d"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_relative_imports_resolve_to_submodules(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "sub" / "__init__.py").write_text("from . import x\nfrom .y import f\n")
    (pkg / "sub" / "x.py").write_text("def g():\n    from .. import top\n")
    (pkg / "sub" / "y.py").write_text("from ..top import h\nimport pkg.sub.x\n")
    known = {"pkg", "pkg.top", "pkg.sub", "pkg.sub.x", "pkg.sub.y"}
    assert imported("pkg.sub", pkg / "sub" / "__init__.py", known) == {"pkg.sub.x", "pkg.sub.y"}
    assert imported("pkg.sub.x", pkg / "sub" / "x.py", known) == {"pkg.top"}
    assert imported("pkg.sub.y", pkg / "sub" / "y.py", known) == {"pkg.top", "pkg.sub.x"}


# the package


def test_the_graph_sees_the_package():
    files = file_graph()
    assert len(files) > 50
    assert "piezocantilever.errors" in files["piezocantilever.config"] | set().union(
        *(files[m] for m in files if m.startswith("piezocantilever.config.")))


def test_no_import_cycle_between_files():
    found = cycles(file_graph())
    assert not found, f"import cycles between files: {describe(found)}"


def test_no_import_cycle_between_packages():
    found = cycles(package_graph(file_graph()))
    assert not found, f"import cycles between packages: {describe(found)}"
