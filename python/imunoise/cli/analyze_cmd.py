"""``imunoise analyze``: each axis's IEEE 952 noise terms from a static log.

Reads the log (any format ``imunoise read`` takes), removes each channel's
mean, computes the overlapping Allan deviation with intervals, identifies
quantization, angle/velocity random walk, bias instability, rate random walk
and rate ramp, and prints them per channel in engineering units with the
continuous-time densities (Kalibr, VINS) and the discrete per-sample forms.
Without a FILE it analyses the built-in simulated gyro of the study.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from imunoise.analysis import Analysis
from imunoise.cli.parser import summary
from imunoise.cli.paths import out_dir
from imunoise.cli.reader_options import add_reader_options, read_log
from imunoise.errors import GuessWarning, InvalidParameterError
from imunoise.file_analysis import AnalyzeOptions, LogData, analyze_data, log_data
from imunoise.report.analysis_report import print_tables, write_report
from imunoise.report.files import write_json, write_text
from imunoise.report.kalibr import kalibr_yaml
from imunoise.simulate import study_gyro
from imunoise.stream_analysis import MODES, THRESHOLD, analyze_streamed, use_streaming

__all__ = ["add_analysis_options", "add_parser", "run"]


def add_parser(sub: Any) -> None:
    """Register ``analyze`` on the sub-command parser ``sub``."""
    p = sub.add_parser(
        "analyze",
        help=summary("analyze"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", nargs="?", help="the log; omit for the built-in simulated gyro")
    add_reader_options(p)
    add_analysis_options(p)
    p.add_argument("--json", type=Path, help="write the result as JSON here")
    p.add_argument("--kalibr", type=Path, help="write a Kalibr imu.yaml here")
    p.add_argument(
        "--kalibr-axis",
        default="max",
        help="axis for the Kalibr values: max (worst, default), mean, or a channel",
    )
    p.add_argument(
        "--kalibr-inflate",
        type=float,
        default=1.0,
        help="factor to inflate the Kalibr values by (default 1: none)",
    )
    p.add_argument("--out", type=out_dir, help="write the report (HTML, Markdown, plots) here")
    p.add_argument("--seed", type=int, default=0, help="seed of the simulated gyro and bootstrap")
    p.add_argument(
        "--stream",
        choices=MODES,
        default="auto",
        help="read the log in chunks, in two passes and bounded memory: auto (default) when "
        "its samples would take more than --stream-threshold bytes as float64, always, or "
        "never (the result is the same; text, .npy, MAT, Parquet, bags and ULogs stream)",
    )
    p.add_argument(
        "--stream-threshold",
        type=float,
        default=THRESHOLD,
        metavar="BYTES",
        help=f"float64 bytes of samples past which --stream auto streams (default {THRESHOLD:g})",
    )
    p.set_defaults(run=run)


def add_analysis_options(p: Any) -> None:
    """Add ``--method``, ``--ci`` and ``--allow-motion`` (shared with ``imunoise batch``)."""
    p.add_argument(
        "--method",
        choices=("fit", "slopes"),
        default="fit",
        help="whole-curve fit (default) or IEEE 952 slope reading",
    )
    p.add_argument("--ci", type=float, default=0.683, help="confidence level (default 0.683)")
    p.add_argument(
        "--allow-motion", action="store_true", help="analyse a log that does not look static"
    )


def _load(args: argparse.Namespace) -> LogData:
    """The channels of the log to analyse (values in SI)."""
    if args.file is None:
        if args.rate not in (None, 100.0):
            raise InvalidParameterError("the simulated gyro is sampled at 100 Hz; drop --rate")
        return LogData(
            values=np.deg2rad(study_gyro(seed=args.seed))[:, None],
            names=["gz"],
            sensors=["gyro"],
            rate=100.0,
            info={
                "path": None,
                "what": "simulated gyro of Hu (2019) Table I: ARW 1.426 deg/sqrt(h), "
                "B 16.726 deg/h, 0.5 h at 100 Hz",
            },
        )
    return log_data(read_log(args), args.file)


@contextlib.contextmanager
def _progress(samples: int) -> Iterator[Callable[[str, int, int], None] | None]:
    """A rich progress bar on stderr for long logs at a terminal; else nothing."""
    if samples < 2_000_000 or not sys.stderr.isatty():
        yield None
        return
    from rich.progress import Progress  # noqa: PLC0415

    with Progress(transient=True) as bar:
        task = bar.add_task("analysing", total=1)

        def step(what: str, done: int, total: int) -> None:
            bar.update(task, description=what, completed=done, total=total)

        yield step


@contextlib.contextmanager
def _stream_progress(size: int, rows: int | None) -> Iterator[Callable[[int, int], None] | None]:
    """A rich bar of both passes on stderr (bytes read, estimated from rows; samples), at a tty."""
    if not sys.stderr.isatty():
        yield None
        return
    from rich.progress import (  # noqa: PLC0415
        BarColumn,
        DownloadColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        DownloadColumn(),
        TextColumn("{task.fields[samples]:,} samples"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, transient=True) as bar:
        task = bar.add_task("pass 1/2: reading", total=2 * size if rows else None, samples=0)
        state = {"rows": rows or 0, "seen": 0, "pass": 1}

        def step(which: int, n: int) -> None:
            if which != state["pass"]:  # pass 1 done: the row count is known now
                state.update({"rows": state["seen"], "seen": 0, "pass": which})
                bar.update(task, description="pass 2/2: Allan sweep", total=2 * size)
            state["seen"] += n
            done = state["seen"] / state["rows"] if state["rows"] else 0.0
            bar.update(
                task,
                completed=size * (which - 1 + min(done, 1.0)),
                samples=state["seen"] + (state["rows"] if which == 2 else 0),
            )

        yield step


def _streamed(args: argparse.Namespace, options: AnalyzeOptions) -> tuple[Analysis, str | None]:
    """The analysis of ``args.file`` read in chunks, guesses printed as ``warning:`` lines."""
    from imunoise.io.chunks import chunk_source  # noqa: PLC0415

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        probe = chunk_source(args.file, **options.read_kwargs())
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    with (
        _stream_progress(probe.size, probe.rows) as step,
        warnings.catch_warnings(),
    ):
        warnings.simplefilter("ignore", GuessWarning)  # printed above
        result = analyze_streamed(args.file, options, source=probe, progress=step)
    print(f"read in chunks (two passes): {args.file}", file=sys.stderr)
    return result


def run(args: argparse.Namespace) -> int:
    """Analyse, print the table, write what was asked for."""
    options = AnalyzeOptions.from_args(args)
    if not (math.isfinite(args.kalibr_inflate) and args.kalibr_inflate > 0):
        raise InvalidParameterError(f"--kalibr-inflate {args.kalibr_inflate}: must be > 0")
    if not (math.isfinite(args.stream_threshold) and args.stream_threshold >= 0):
        raise InvalidParameterError(
            f"--stream-threshold {args.stream_threshold:g}: give a number of bytes >= 0"
        )
    if args.file is not None and use_streaming(
        args.file, options, args.stream, args.stream_threshold
    ):
        result, topic = _streamed(args, options)
    else:
        data = _load(args)
        result, topic = analyze_data(data, options), data.topic
    # Build every output before writing any, so an error writes nothing.
    yaml = None
    if args.kalibr:
        yaml = kalibr_yaml(
            result, axis=args.kalibr_axis, inflate=args.kalibr_inflate, rostopic=topic
        )
    print_tables(result, file=sys.stdout)
    if args.json:
        write_json(args.json, result.to_dict())
        print(f"wrote {args.json}", file=sys.stderr)
    if yaml is not None:
        write_text(args.kalibr, yaml)
        print(f"wrote {args.kalibr}", file=sys.stderr)
    if args.out:
        for p in write_report(result, args.out, options.settings()):
            print(f"wrote {p}", file=sys.stderr)
    return 0
