"""``imunoise batch``: analyse many logs on a Dask cluster, with a fleet summary.

Each log is one ``imunoise analyze`` task on Dask's distributed scheduler:
a local cluster (one worker process per core, or --workers) by default, your
cluster with --scheduler tcp://HOST:8786 (its workers must see the logs and
--out at the same paths). FILES may be globs (quote them; ** recurses).

--out DIR gets one folder per log (analysis.json, report/), and
summary.csv, summary.json (one row per log: status ok or failed, the error,
every channel's N, B and K with intervals) and spread_<sensor>_<term>.png.
A bad log is a failed row and does not stop the others. A re-run skips the
logs whose results are there and current (same file content, options and
imunoise version), so a killed batch resumes.

Exit status: 0 every log ok, 1 some failed, 2 bad usage or input.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from imunoise.batch import connect, expand, run_batch, write_summary
from imunoise.cli.analyze_cmd import add_analysis_options
from imunoise.cli.parser import summary
from imunoise.cli.paths import out_dir
from imunoise.cli.reader_options import add_reader_options
from imunoise.errors import InvalidParameterError
from imunoise.file_analysis import AnalyzeOptions

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> None:
    """Register ``batch`` on the sub-command parser ``sub``."""
    p = sub.add_parser(
        "batch",
        help=summary("batch"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("files", nargs="+", metavar="FILES", help="logs or globs ('units/*/imu.bag')")
    p.add_argument("--out", type=out_dir, required=True, help="output folder")
    add_reader_options(p)
    add_analysis_options(p)
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap intervals")
    g = p.add_argument_group("the cluster")
    g.add_argument("--scheduler", help="address of a running Dask scheduler (tcp://HOST:8786)")
    g.add_argument("--workers", type=int, help="workers of the local cluster (default: cores)")
    g.add_argument(
        "--retries",
        type=int,
        default=2,
        help="times a task is tried again after its worker died or it raised (default 2)",
    )
    g.add_argument(
        "--connect-timeout",
        type=float,
        default=5.0,
        help="seconds to wait for the scheduler to answer (default 5)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Expand the files, run the batch, write the summary; 0 all ok, 1 some failed."""
    options = AnalyzeOptions.from_args(args)
    files = expand(args.files, exclude=args.out)
    if args.retries < 0:
        raise InvalidParameterError(f"--retries {args.retries}: give 0 or more")
    if not args.connect_timeout > 0:
        raise InvalidParameterError(f"--connect-timeout {args.connect_timeout}: must be > 0 s")
    n = args.workers
    size = f"{n} worker{'s' * (n != 1)}" if n else "one worker per core"
    where = args.scheduler or f"a local cluster of {size}"
    print(f"analysing {len(files)} logs on {where}", file=sys.stderr)

    def progress(row: dict[str, Any], done: int, total: int) -> None:
        state = "ok (current, skipped)" if row.get("reused") else row.get("status", "failed")
        what, err = str(row.get("file")), row.get("error")
        if err:  # the reader's messages open with the file already
            what = err if err.startswith(what) else f"{what}: {err}"
        print(f"[{done}/{total}] {state} {what}", file=sys.stderr)

    with connect(
        args.scheduler,
        workers=args.workers,
        retries=args.retries,
        timeout=args.connect_timeout,
    ) as client:
        if not client.scheduler_info().get("workers"):
            print("warning: the scheduler has no workers yet; waiting for some", file=sys.stderr)
        result = run_batch(client, files, args.out, options, retries=args.retries, on_done=progress)
    for p in write_summary(result, args.out):
        print(f"wrote {p}", file=sys.stderr)
    ok = len(result.rows) - result.failed
    print(
        f"{ok} of {len(result.rows)} logs ok ({result.reused} current, skipped), "
        f"{result.failed} failed",
        file=sys.stderr,
    )
    return 0 if result.failed == 0 else 1
