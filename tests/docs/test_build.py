"""The documentation site builds with warnings as errors, by the README's own
strict build command (``sphinx-build -W --keep-going ...``).

A broken cross-reference, a docstring that is not valid reStructuredText, a
tutorial or figure script that fails, or a how-to command that exits with
an error fails this test. The build runs the tutorials (examples/), the
figure scripts (docs/figures_src/) and the how-to commands.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

for name in ("sphinx", "myst_parser", "numpydoc", "sphinx_gallery", "sphinxarg", "furo"):
    pytest.importorskip(name)


def _readme_build() -> list[str]:
    """The README's strict build, ``sphinx-build -W --keep-going ... SOURCE OUTPUT``."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    line = next(ln for ln in readme.splitlines() if ln.startswith("sphinx-build -W"))
    return shlex.split(line)


@pytest.mark.slow
def test_site_builds_without_warnings(tmp_path):
    # the README's command as it is written, into a folder of the test's own
    argv = _readme_build()
    out = tmp_path / "html"
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT / "src"))
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", *argv[1:-2], "-q", str(ROOT / argv[-2]), str(out)],
        cwd=ROOT, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-6000:]
    pages = {p.relative_to(out).as_posix() for p in out.rglob("*.html")}
    # every part of the site is there
    for page in ("index.html", "getting_started.html", "theory.html", "conventions.html",
                 "cli.html", "api/index.html", "api/generated/piezocantilever.html",
                 "tutorials/index.html", "figures/index.html", "howto/index.html"):
        assert page in pages, page
    # one how-to page per subcommand of the parser
    from piezocantilever.cli.main import build_parser
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for command in sub.choices:
        assert f"howto/{command}.html" in pages, command
    # the tutorials ran and drew their figures
    tutorials = [p for p in pages if p.startswith("tutorials/") and p != "tutorials/index.html"]
    assert len(tutorials) >= len(list((ROOT / "examples").glob("*.py")))
    assert list((out / "_images").glob("sphx_glr_*quickstart*_001.png"))
    # the command-line reference lists every subcommand's options
    cli = (out / "cli.html").read_text()
    assert "estimate-force" in cli and "--trajectory" in cli
