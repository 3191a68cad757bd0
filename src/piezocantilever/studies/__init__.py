"""The paper's studies and the project's own: each a function that computes
numbers (checked by tests) and a writer of figures and tables."""

from pathlib import Path


def write_outputs(out_dir, tables: dict = (), figures: dict = ()) -> None:
    """Write each table (file name -> columns) as CSV, then each figure (file
    name -> Figure) in its suffix's format, under ``out_dir``, atomically."""
    from ..io import write_csv
    from ..plotting import save_figure
    for name, cols in dict(tables).items():
        write_csv(Path(out_dir) / name, cols)
    for name, fig in dict(figures).items():
        save_figure(fig, Path(out_dir) / name)
