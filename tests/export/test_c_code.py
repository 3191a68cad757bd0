"""The generated C: warning-free under the strict flags for every estimator,
both precisions and both controllers; nothing but <math.h>/<stdint.h>; no
dynamic memory, no mutable static or global state; names checked."""

import re
import subprocess

import pytest

from piezocantilever.export import ExportError, check_name, generate
from piezocantilever.export.verify import CFLAGS

SINGLE_FLAGS = ("-Wdouble-promotion", "-Wfloat-conversion")  # no silent double in float code


def _compile_object(cc, tmp_path, src, *, single):
    (tmp_path / f"{src.name}.h").write_text(src.header)
    (tmp_path / f"{src.name}.c").write_text(src.source)
    obj = tmp_path / f"{src.name}.o"
    flags = list(CFLAGS) + (list(SINGLE_FLAGS) if single else [])
    r = subprocess.run([cc, *flags, "-c", str(tmp_path / f"{src.name}.c"), "-o", str(obj)],
                       capture_output=True, text=True)
    assert r.returncode == 0 and not r.stderr.strip(), r.stderr
    return obj


def _static_data_symbols(obj):
    """Symbols of the object in writable data or bss (global or static state)."""
    r = subprocess.run(["nm", str(obj)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip("nm is not available to list the object's symbols")
    return [ln for ln in r.stdout.splitlines() if re.match(r"^\S*\s+[bBdDcCgGsS]\s", ln)]


def _assert_self_contained(src):
    text = src.header + src.source
    includes = re.findall(r"#\s*include\s*([<\"][^>\"]+[>\"])", text)
    assert set(includes) <= {"<math.h>", "<stdint.h>", f'"{src.name}.h"'}, includes
    for word in ("malloc", "calloc", "realloc", "free(", "alloca", "printf", "FILE"):
        assert word not in text, word
    for line in text.splitlines():
        s = line.strip()
        if re.match(r"static\b", s) and not s.startswith("static const"):
            # a static that is not const must be a function definition at file scope
            assert line.startswith("static ") and "(" in s and "=" not in s, line
    # every file-scope declaration is a const table, a function, a type or a macro
    for line in src.source.splitlines():
        if line and not line[0].isspace() and line[0] not in "#/*}{":
            assert line.startswith(("static const", "static ", "void ", f"{src.name}_real ")), \
                line


def _estimator_case(name, base):
    return pytest.param(name, base, id=f"{name}-{base}")


@pytest.mark.parametrize("precision", ["double", "single"])
@pytest.mark.parametrize("name,base", [_estimator_case(n, b) for n in
                                       ("kalman", "inverse", "lpm", "observer")
                                       for b in ("position", "acceleration")])
def test_estimator_compiles_warning_free_and_self_contained(cc, tmp_path, est_design, name,
                                                            base, precision):
    d = est_design(name, base)
    src = generate(d, name="pc_force", precision=precision)
    _assert_self_contained(src)
    obj = _compile_object(cc, tmp_path, src, single=precision == "single")
    assert _static_data_symbols(obj) == []


@pytest.mark.parametrize("precision", ["double", "single"])
@pytest.mark.parametrize("controller,estimator", [("mrcpe", "kalman"), ("pi", "kalman"),
                                                  ("mrcpe", "observer"), ("pi", "inverse")])
def test_controller_compiles_warning_free_and_self_contained(cc, tmp_path, ctrl_design,
                                                             controller, estimator, precision):
    d = ctrl_design(controller, estimator)
    src = generate(d, name="pc_loop", precision=precision)
    _assert_self_contained(src)
    assert "pc_loop_reset(pc_loop_state *s, pc_loop_real stage_position_m)" in src.header
    obj = _compile_object(cc, tmp_path, src, single=precision == "single")
    assert _static_data_symbols(obj) == []


def test_every_constant_is_commented_with_a_unit(est_design, ctrl_design):
    for d in (est_design("kalman"), est_design("observer"), ctrl_design("mrcpe")):
        src = generate(d, name="pc_force").source
        decls = re.findall(r"(/\*(?:[^*]|\*(?!/))*\*/)\nstatic const pc_force_real (pc_force_\w+)",
                           src)
        names = re.findall(r"^static const pc_force_real (pc_force_\w+)", src, re.M)
        assert names and len(decls) == len(names)
        for comment, _ in decls:
            assert re.search(r"\[[^\]]+\] \*/$", comment), comment


def test_single_precision_code_has_no_double_literal(est_design):
    src = generate(est_design("observer"), name="pc_force", precision="single").source
    body = re.sub(r"/\*.*?\*/", "", src, flags=re.S)
    # every floating literal carries the f suffix
    lits = re.findall(r"(?<![\w.])(\d+\.\d*(?:e[+-]?\d+)?|\d+e[+-]?\d+)(f?)(?![\w.])", body)
    assert lits and all(suffix == "f" for _, suffix in lits)
    assert "typedef float pc_force_real;" in generate(est_design("observer"), name="pc_force",
                                                      precision="single").header


@pytest.mark.parametrize("name,match", [
    ("1abc", "not a C identifier"), ("a-b", "not a C identifier"), ("", "not a C identifier"),
    ("pc force", "not a C identifier"), ("int", "C keyword"), ("while", "C keyword"),
    ("_Bool", "C keyword"), ("_pc", "reserves"), ("isforce", "reserves"),
    ("strain", "reserves"), ("EFORCE", "reserves"), ("math", "shadow"), ("check", "shadow"),
    ("Stdio", "shadow"), ("x" * 25, "at most 24"), (3, "not a C identifier")])
def test_bad_names_are_refused(name, match):
    with pytest.raises(ExportError, match=match):
        check_name(name)


@pytest.mark.parametrize("name", ["pc_force", "PC1", "afm_loop_2", "x"])
def test_good_names_pass(name):
    assert check_name(name) == name


@pytest.mark.parametrize("module", ["piezocantilever.export",
                                    "piezocantilever.export.designs"])
def test_docstring_examples(module):
    import doctest
    import importlib
    res = doctest.testmod(importlib.import_module(module), verbose=False)
    assert res.attempted > 0 and res.failed == 0


def test_single_precision_refuses_constants_beyond_float32(est_design):
    import dataclasses

    from piezocantilever.export.realization import const
    d = est_design("lpm")
    huge = dataclasses.replace(d, constants=d.constants + (const("BIG", 1e39, "1", "x"),))
    with pytest.raises(ExportError, match="float32 range"):
        generate(huge, name="pc_force", precision="single")
    assert "pc_force_step" in generate(huge, name="pc_force").header


def test_every_template_the_generator_renders_ships_with_the_package():
    """The C templates are package data (pyproject's package-data lists them):
    every file a render() call names is found through importlib.resources."""
    import re
    from importlib import resources
    from pathlib import Path

    import piezocantilever.export as pkg
    from piezocantilever.export.templates import text
    names = set()
    for f in Path(pkg.__file__).parent.glob("*.py"):
        names |= set(re.findall(r'render\(\s*"([a-z_]+\.[ch])"', f.read_text()))
        names |= set(re.findall(r'"([a-z_]+\.c)" if', f.read_text()))
    assert {"check.c", "replay.c", "controller_step.c", "estimate.c", "header.h"} <= names
    shipped = {p.name for p in resources.files("piezocantilever.export.templates").iterdir()}
    assert names <= shipped
    assert all(text(n).strip() for n in names)
    toml = (Path(pkg.__file__).parents[3] / "pyproject.toml").read_text()
    assert "export/templates/*.c" in toml and "export/templates/*.h" in toml
