"""``imunoise demo``: the whole tool on its built-in data, no files needed.

Runs, on the built-in simulated gyro of Hu (2019) (0.5 h at 100 Hz, ARW
1.426 deg/sqrt(h), bias instability 16.726 deg/h):

1. ``imunoise analyze``: the noise terms of the raw gyro (Q, N, B, K, R
   with intervals, continuous and discrete forms);
2. ``imunoise paper --out DIR``: the study's three experiments, Table I
   beside the study's published numbers, the conclusions computed from
   the numbers, and the report (report.html, self-contained; report.md;
   paper.json; the figures) in DIR (default ./imunoise-demo).

Equivalent to ``imunoise analyze && imunoise paper --out imunoise-demo``.
"""

from __future__ import annotations

import argparse
from typing import Any

from imunoise.cli.parser import summary
from imunoise.cli.paths import out_dir

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> None:
    """Register ``demo`` on the sub-command parser ``sub``."""
    p = sub.add_parser(
        "demo",
        help=summary("demo"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=out_dir, default="imunoise-demo", help="report folder")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Analyse the built-in gyro, then run ``paper`` into ``--out``."""
    from imunoise.cli import analyze_cmd, paper_cmd  # noqa: PLC0415
    from imunoise.cli.parser import build_parser  # noqa: PLC0415

    print("== imunoise analyze: the noise terms of the built-in raw gyro\n")
    analyze_cmd.run(build_parser("analyze").parse_args(["analyze"]))
    print("\n== imunoise paper: the study's experiments, Table I beside its numbers\n")
    paper_cmd.run(build_parser("paper").parse_args(["paper", "--out", str(args.out)]))
    print(f"\nreport: {(args.out / 'report.html').resolve()} (open it in a browser)")
    return 0
