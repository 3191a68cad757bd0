"""A private name (one leading underscore, not a dunder) is used only in its
own module.

Every module of ``src/piezocantilever`` is parsed with :mod:`ast`. A use
across modules is ``from .x import _y`` (anywhere, also inside functions)
or ``x._y`` where ``x`` is bound to a project module. A private *module*
(``cli/_data.py``) is private to its package: the modules of that package
may import it, nobody else.
"""

from __future__ import annotations

import ast

from sourcegraph import import_base, modules

# (importing module, "module.name" it uses) still waiting for their public home;
# the list only shrinks
ALLOWED: set[tuple[str, str]] = set()


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _parent(module: str) -> str:
    return module.rsplit(".", 1)[0]


def _package(name: str, path) -> str:
    """The package a module belongs to (a package's ``__init__`` is its own)."""
    return name if path.name == "__init__.py" else _parent(name)


def _bindings(name, path, tree, known) -> dict[str, str]:
    """Local names bound to project modules: ``import a.b as c``, ``from . import x``."""
    bound = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.asname and a.name in known:
                    bound[a.asname] = a.name
                elif not a.asname and a.name.split(".")[0] == "piezocantilever":
                    bound["piezocantilever"] = "piezocantilever"
        elif isinstance(node, ast.ImportFrom):
            base = import_base(name, path, node)
            for a in node.names:
                if f"{base}.{a.name}" in known:
                    bound[a.asname or a.name] = f"{base}.{a.name}"
    return bound


def _dotted(node: ast.AST, bound: dict[str, str]) -> str | None:
    """The module an expression like ``x`` or ``x.sub`` names, if any."""
    if isinstance(node, ast.Name):
        return bound.get(node.id)
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value, bound)
        return None if head is None else f"{head}.{node.attr}"
    return None


def uses(name, path, known) -> set[str]:
    """The private names of other project modules that module ``name`` uses,
    as ``"module.name"``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    bound = _bindings(name, path, tree, known)
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = import_base(name, path, node)
            if base not in known:
                continue
            for a in node.names:
                target = f"{base}.{a.name}"
                if _private(a.name) and not (target in known
                                             and _package(name, path) == _parent(target)):
                    found.add(target)
        elif isinstance(node, ast.Attribute) and _private(node.attr):
            owner = _dotted(node.value, bound)
            if owner in known and owner != name:
                found.add(f"{owner}.{node.attr}")
    return found


def test_the_check_sees_private_uses(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "sub" / "x.py").write_text("from ..top import _hidden, public\nfrom . import _own\n")
    (pkg / "sub" / "y.py").write_text("from .. import top\ndef f():\n    return top._h(), top.__name__\n")
    (pkg / "z.py").write_text("from .sub import _own\n")
    (pkg / "sub" / "__init__.py").write_text("from . import _own\nfrom ._own import _x\n")
    known = {"pkg", "pkg.top", "pkg.sub", "pkg.sub.x", "pkg.sub.y", "pkg.sub._own", "pkg.z"}
    assert uses("pkg.sub.x", pkg / "sub" / "x.py", known) == {"pkg.top._hidden"}
    assert uses("pkg.sub.y", pkg / "sub" / "y.py", known) == {"pkg.top._h"}
    assert uses("pkg.z", pkg / "z.py", known) == {"pkg.sub._own"}
    assert uses("pkg.sub", pkg / "sub" / "__init__.py", known) == {"pkg.sub._own._x"}


def test_no_private_name_is_used_across_modules():
    known = modules()
    found = {(name, use) for name, path in known.items() for use in uses(name, path, known)}
    new = sorted(found - ALLOWED)
    assert not new, "private names used outside their module: " + "; ".join(
        f"{a} uses {b}" for a, b in new)
    # the allow-list only shrinks: an entry that is fixed leaves it
    assert not ALLOWED - found, sorted(ALLOWED - found)
