"""The code's citations of docs/theory.md point at sections that exist, and the
repository cites no file outside itself.

Docstrings, comments and messages cite the theory document as
``docs/theory.md section N``, ``sections N-M``, ``sections N and M`` or
``section N.M``, sometimes broken over a line (with comment markers or string
quotes between the two words). Every such number must be a ``## N.`` heading
(``### N.M`` for a subsection) of the document.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
THEORY = ROOT / "docs" / "theory.md"
PACKAGE = ROOT / "src" / "piezocantilever"
SCANNED = ("src", "tests", "benchmarks", "examples")

# Between "docs/theory.md" and "section": white space (line breaks included),
# comment markers, string quotes and prefixes, "+" of a concatenation, "(".
_GAP = r"""(?:[\s#"'+(]|(?<![A-Za-z0-9_])[rRbBuUfF]{1,2}(?=["']))*"""
_NUMBER = r"\d+(?:\.\d+)?"
_ITEM = rf"{_NUMBER}(?:\s*[-\u2013]\s*{_NUMBER})?"
CITATION = re.compile(
    rf"docs/theory\.md{_GAP}sections?\b\s*(?P<numbers>{_ITEM}"
    rf"(?:\s*(?:,|and|&)\s*{_ITEM})*)")
HEADING = re.compile(r"^## (\d+)\. \S", re.MULTILINE)
SUBHEADING = re.compile(r"^### (\d+\.\d+) \S", re.MULTILINE)

# Repository-relative paths cited in docstrings and comments: a slash, no scheme.
CITED_PATH = re.compile(r"(?<![\w./:-])((?:[\w.-]+/)+[\w.-]+\.(?:md|toml|py))\b")

# Built at run time, so that this file does not itself mention them.
FORBIDDEN = ("MODEL" + ".md", ".." + "/shared")


def _files(top: str, suffix: str | None = ".py"):
    base = ROOT / top
    if not base.is_dir():
        return []
    out = []
    for p in sorted(base.rglob("*")):
        if not p.is_file() or "__pycache__" in p.parts or p.suffix in (".pyc", ".pyo"):
            continue
        if suffix is None or p.suffix == suffix:
            out.append(p)
    return out


def _theory_text() -> str:
    assert THEORY.is_file(), f"{THEORY.relative_to(ROOT)} is missing"
    return THEORY.read_text(encoding="utf-8")


def _sections() -> tuple[set[int], set[str]]:
    text = _theory_text()
    return {int(n) for n in HEADING.findall(text)}, set(SUBHEADING.findall(text))


def _numbers(spec: str) -> list[str]:
    """'3-5 and 9' -> ['3', '4', '5', '9']; '6.3' -> ['6.3']."""
    out = []
    for item in re.split(r"\s*(?:,|and|&)\s*", spec.strip()):
        ends = re.split(r"\s*[-\u2013]\s*", item)
        if len(ends) == 2 and "." not in item:
            lo, hi = int(ends[0]), int(ends[1])
            assert lo <= hi, f"reversed section range {item!r}"
            out.extend(str(n) for n in range(lo, hi + 1))
        else:
            out.extend(ends)
    return out


def citations(text: str) -> list[tuple[int, str, str]]:
    """(line, cited text, section number) of every citation in ``text``."""
    found = []
    for m in CITATION.finditer(text):
        line = text.count("\n", 0, m.start()) + 1
        cited = " ".join(m.group(0).split())
        found.extend((line, cited, n) for n in _numbers(m.group("numbers")))
    return found


def _all_citations():
    here = Path(__file__).resolve()
    for top in SCANNED:
        for path in _files(top):
            if path.resolve() == here:  # its examples are the parser's test cases
                continue
            for line, cited, number in citations(path.read_text(encoding="utf-8")):
                yield path.relative_to(ROOT).as_posix(), line, cited, number


# -- the parser itself ------------------------------------------------------------

@pytest.mark.parametrize("text, numbers", [
    ("(docs/theory.md section 4)", ["4"]),
    ("docs/theory.md sections 6-7, choice (d)", ["6", "7"]),
    ("docs/theory.md sections 3 and 9).", ["3", "9"]),
    ("(docs/theory.md sections 3-5 and 9)", ["3", "4", "5", "9"]),
    ("docs/theory.md section 6 (a): non-causal", ["6"]),
    ("docs/theory.md section 6.3", ["6.3"]),
    ('(eqs. 1-12, docs/theory.md\n    section 3), state', ["3"]),
    ('"... docs/theory.md "\n                    "section 7)")', ["7"]),
    ("# docs/theory.md\n    # section 10: sliding-mode terms", ["10"]),
    ("docs/theory.md section 2. The stage", ["2"]),
])
def test_citation_parser(text, numbers):
    assert [n for _, _, n in citations(text)] == numbers


def test_citation_parser_ignores_other_documents():
    assert citations("see README.md section 4 and the paper's section IV") == []


def test_a_missing_section_would_be_reported():
    sections, subsections = _sections()
    cited = [n for _, _, n in citations("docs/theory.md sections 98-99 and 2.99")]
    assert cited == ["98", "99", "2.99"]
    assert 15 in sections and 98 not in sections and "2.99" not in subsections


# -- the document -----------------------------------------------------------------

def test_theory_headings_are_numbered_in_order():
    # sections 1-15 (15 the errata), then the later sections in increasing order
    text = _theory_text()
    numbers = [int(n) for n in HEADING.findall(text)]
    assert numbers[:15] == list(range(1, 16)), f"'## N. Title' headings in order: {numbers}"
    assert all(a < b for a, b in zip(numbers, numbers[1:])), numbers
    # every level-2 heading is a numbered section, every subsection sits in its section
    level2 = re.findall(r"^## (.*)$", text, re.MULTILINE)
    assert all(re.match(r"\d+\. \S", h) for h in level2), level2
    current = 0
    for line in text.splitlines():
        m = re.match(r"^## (\d+)\. ", line)
        if m:
            current = int(m.group(1))
        m = re.match(r"^### (\d+)\.(\d+) ", line)
        if m:
            assert int(m.group(1)) == current, f"subsection {line!r} outside section {current}"


def test_theory_names_no_file_outside_the_repository():
    text = _theory_text()
    for word in FORBIDDEN:
        assert word not in text, f"docs/theory.md mentions {word!r}"
    # no absolute path: paths in the document are repository-relative
    absolute = re.findall(r"(?:^|[\s(`'\"])(/[\w.-]+/[\w./-]*)", text, re.MULTILINE)
    assert not absolute, f"docs/theory.md names absolute paths: {absolute}"


# -- the citations ----------------------------------------------------------------

def test_the_code_cites_the_theory():
    assert sum(1 for _ in _all_citations()) > 20


def test_every_cited_section_exists():
    sections, subsections = _sections()
    missing = []
    for path, line, cited, number in _all_citations():
        ok = number in subsections if "." in number else int(number) in sections
        if not ok:
            missing.append(f"{path}:{line}: {cited!r} (no section {number})")
    assert not missing, "citations of missing sections:\n" + "\n".join(missing)


def test_no_file_outside_the_repository_is_mentioned():
    offenders = []
    for top in ("src", "tests"):
        for path in _files(top, suffix=None):
            try:
                text = path.read_text(encoding="utf-8")
            except UnicodeDecodeError:
                continue
            for word in FORBIDDEN:
                if word in text:
                    line = text.count("\n", 0, text.index(word)) + 1
                    offenders.append(f"{path.relative_to(ROOT).as_posix()}:{line}: {word}")
    assert not offenders, "\n".join(offenders)


def _docstrings_and_comments(source: str) -> list[tuple[int, str]]:
    """(line, text) of every docstring and comment of a module."""
    out = []
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = getattr(node, "body", [])
            if body and isinstance(body[0], ast.Expr) \
                    and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                out.append((body[0].lineno, body[0].value.value))
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            out.append((tok.start[0], tok.string))
    return out


def _resolves(cited: str) -> bool:
    return any((base / cited).is_file() for base in (ROOT, PACKAGE, ROOT / "src"))


def test_every_cited_repository_file_exists():
    missing = []
    for path in _files("src"):
        for line, text in _docstrings_and_comments(path.read_text(encoding="utf-8")):
            for m in CITED_PATH.finditer(text):
                cited = m.group(1)
                if cited.startswith(("http", "www.")) or not _resolves(cited):
                    missing.append(f"{path.relative_to(ROOT).as_posix()}:{line}: {cited}")
    assert not missing, "cited files that do not exist:\n" + "\n".join(missing)


def test_path_pattern():
    text = "see config/presets/prc400.toml and benchmarks/bench_simulate.py, not x.py"
    assert CITED_PATH.findall(text) == ["config/presets/prc400.toml",
                                        "benchmarks/bench_simulate.py"]
    assert _resolves("config/presets/prc400.toml")
    assert not _resolves("config/presets/none.toml")
