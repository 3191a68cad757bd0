"""``piezocantilever reproduce``: every implemented study, figures + tables."""

from __future__ import annotations

from .common import progress


def register(sub) -> None:
    p = sub.add_parser("reproduce", help="run the paper's studies into a folder "
                                         "(figures, CSV tables, summary.json)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--quick", action="store_true", help="fewer points, for a fast check")
    p.add_argument("--only", nargs="+", default=None, metavar="STUDY",
                   help="run only these studies")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..studies.reproduce import reproduce
    summary = reproduce(args.out, quick=args.quick, only=args.only, progress=progress)
    progress(f"wrote {args.out}/summary.json ({len(summary)} studies)")
    return 0
