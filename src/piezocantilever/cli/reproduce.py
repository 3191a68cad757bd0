"""``piezocantilever reproduce``: every implemented study, figures + tables.

The studies write into a staged copy of ``--out``, moved into place when
all of them have run: a failed or interrupted run leaves the folder as it was.
"""

from __future__ import annotations

from ..studies.reproduce import STUDIES
from ..io.naming import snake_keys
from .common import add_output_arguments, command, conclude, declare_outputs, note


def register(sub) -> None:
    p = command(sub, "reproduce", run, config=False, help="run the paper's studies into a "
                                                          "folder (figures, CSV tables, "
                                                          "summary.json)")
    add_output_arguments(p, out="output folder: one subfolder per study, and summary.json",
                         out_required=True, metavar="FOLDER",
                         json="print summary.json on stdout as one JSON object")
    p.add_argument("--quick", action="store_true", help="fewer points, for a fast check")
    p.add_argument("--only", nargs="+", default=None, metavar="STUDY",
                   choices=[n for n, _ in STUDIES],
                   help="run only these studies: " + ", ".join(n for n, _ in STUDIES))


def run(args) -> int:
    from pathlib import Path

    from ..studies.reproduce import reproduce
    outs, out, _ = declare_outputs(args, out_kind="folder")
    with outs.transaction() as tx:
        stage = tx.path(Path(out) / "summary.json").parent
        summary = reproduce(stage, quick=args.quick, only=args.only)
    summary = snake_keys(summary)
    conclude(args, summary, text=lambda: print("\n".join(
        f"{name:<14} {s['elapsed_s']:>8.3g} s" for name, s in summary.items())))
    note(f"wrote {Path(out) / 'summary.json'} and {len(summary)} study folders")
    return 0
