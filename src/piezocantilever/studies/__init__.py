"""The paper's studies and the project's own: each a function that computes
numbers (checked by tests) and a writer of figures and tables."""

from pathlib import Path

from ..io import write_csv


def write_outputs(out_dir, tables: dict | None = None, figures: dict | None = None) -> None:
    """Write each table (file name -> columns) as CSV, then each figure (file
    name -> Figure) in its suffix's format, under ``out_dir``, atomically."""
    from ..plotting import save_figure  # matplotlib is optional
    for name, cols in (tables or {}).items():
        write_csv(Path(out_dir) / name, cols)
    for name, fig in (figures or {}).items():
        save_figure(fig, Path(out_dir) / name)
