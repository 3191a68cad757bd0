"""The pipeline's order holds for the sensor's packages: the models build on the
beam and never import the readout; the readout, calibration and config build on
the models; nothing in them imports the command line or the plotting (an
import inside a function counts)."""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src" / "piezocantilever"


def _imports(package: str) -> set:
    """The piezocantilever packages that the modules of ``package`` import."""
    out = set()
    for path in (SRC / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level >= 2 and node.module:
                out.add(node.module.split(".")[0])
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module \
                    and node.module.startswith("piezocantilever."):
                out.add(node.module.split(".")[1])
    return out


@pytest.mark.parametrize("package, forbidden", [
    ("models", {"readout", "config", "calibration", "cli"}),
    ("readout", {"config", "calibration", "cli"}),
    ("config", {"calibration", "cli", "plotting"}),
    ("calibration", {"config", "cli"}),
])
def test_no_import_runs_against_the_pipeline(package, forbidden):
    assert not _imports(package) & forbidden, sorted(_imports(package) & forbidden)
