"""``imunoise info``: what an IMU log holds, like ``rosbag info`` for IMU data.

Prints the format, the topics or columns of the file, the channels read
(their unit in the file and in imunoise, mean, standard deviation, range),
the number of samples, duration and rate, and the timing report: jitter,
gaps, repeated and backward timestamps, NaN/Inf samples, and what --fill
did. For an MDF file it lists the channel groups (raster, samples,
channels with units and conversions); for a CAN log the ids (frames, rate,
and with ``--dbc`` the message and the signals it decodes), even when no
channel is chosen yet. ``--json PATH`` also writes all of it as JSON.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from imunoise.cli.parser import summary
from imunoise.cli.reader_options import add_reader_options, read_log
from imunoise.errors import MissingDataError, MixedRasterError
from imunoise.io import detect
from imunoise.report.files import write_json

if TYPE_CHECKING:
    from collections.abc import Mapping

    from imunoise.recording import Recording

__all__ = ["add_parser", "channel_stats", "describe", "run"]


def add_parser(sub: Any) -> None:
    """Register ``info`` on the sub-command parser ``sub``."""
    p = sub.add_parser(
        "info",
        help=summary("info"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "file",
        help="the log (CSV, .npy/.npz, .mat, Parquet, ROS bag, .ulg, .rda, MDF, CAN log)",
    )
    add_reader_options(p)
    p.add_argument("--json", type=Path, help="also write the report as JSON here")
    p.set_defaults(run=run)


def channel_stats(rec: Recording) -> list[dict[str, Any]]:
    """Per channel: mean, std, min, max of the finite samples (in the channel's unit)."""
    out = []
    for i, c in enumerate(rec.channels):
        v = rec.values[:, i]
        v = v[np.isfinite(v)]
        stats = (
            (float(v.mean()), float(v.std()), float(v.min()), float(v.max()))
            if v.size
            else (math.nan,) * 4
        )
        d: dict[str, Any] = dict(c.to_dict())
        d.update(
            zip(
                ("mean", "std", "min", "max"),
                (s if math.isfinite(s) else None for s in stats),
                strict=True,
            )
        )
        out.append(d)
    return out


def _g(v: float | None) -> str:
    return "-" if v is None else f"{v:.6g}"


def _bench_lines(meta: Mapping[str, Any]) -> list[str]:
    """The MDF channel groups or the CAN ids of the file, when it is one of those."""
    if "groups" in meta:
        from imunoise.io.mdf import inventory_lines  # noqa: PLC0415  (asammdf when needed)

        return inventory_lines(meta)
    if "can_ids" in meta:
        from imunoise.io.can import inventory_lines as can_lines  # noqa: PLC0415

        return can_lines(meta)
    return []


def describe(rec: Recording) -> str:
    """The report ``imunoise info`` prints."""
    t = rec.timing
    lines = [f"file:      {rec.source}", f"format:    {rec.format}"]
    meta = rec.meta
    if "topics" in meta:
        topics = meta["topics"]
        lines.append(f"topic:     {meta.get('topic')}")
        if isinstance(topics, dict):
            lines.append("topics:")
            lines += [
                f"  {name:<40} {v['type']:<32} {v['messages']:>9} msgs"
                for name, v in sorted(topics.items())
            ]
        else:
            lines.append(f"topics:    {', '.join(topics)}")
    if "columns" in meta:
        lines.append(f"columns:   {', '.join(map(str, meta['columns']))}")
    if "variables" in meta:
        lines.append(
            "variables: " + ", ".join(f"{k} {tuple(v)}" for k, v in meta["variables"].items())
        )
    if "object" in meta:
        lines.append(f"object:    {meta['object']} (of {', '.join(meta['objects'])})")
    lines += _bench_lines(meta)
    if "time_column" in meta:
        lines.append(f"time:      column {meta['time_column']!r}")
    mean = f"; mean {t.mean_rate:.6g} Hz" if math.isfinite(t.mean_rate) else ""
    lines += [
        f"samples:   {len(rec)}",
        f"duration:  {t.duration:.6g} s",
        f"rate:      {t.rate:.6g} Hz nominal (from {t.rate_source}){mean}",
        "channels:",
        (
            f"  {'name':<6} {'kind':<6} {'unit':<7} {'file unit':<18} {'mean':>12} {'std':>12} "
            f"{'min':>12} {'max':>12}  source"
        ),
    ]
    for d in channel_stats(rec):
        lines.append(
            f"  {d['name']:<6} {d['kind']:<6} {d['unit'] or '-':<7} {d['source_unit'] or '-':<18} "
            f"{_g(d['mean']):>12} {_g(d['std']):>12} {_g(d['min']):>12} {_g(d['max']):>12}  "
            f"{d['source']}"
        )
    stamps = "timestamps from the log" if t.timestamps else "no timestamps in the log: k / rate"
    lines += [
        f"timing:    {stamps}",
        (
            f"  jitter:    std {t.jitter:.3g} s, max |dt - T| {t.max_jitter:.3g} s "
            f"({100 * t.max_jitter / t.period:.3g} % of T = {t.period:.6g} s)"
        ),
        f"  gaps:      {t.gaps}"
        + (
            f" ({t.missing_time:.6g} s missing, largest step {t.largest_gap:.6g} s, "
            f"first after sample {t.first_gap})"
            if t.gaps
            else ""
        ),
        f"  repeats:   {t.repeats}" + (f" (first at sample {t.first_repeat})" if t.repeats else ""),
        f"  backward:  {t.backward}"
        + (f" (first after sample {t.first_backward})" if t.backward else ""),
        f"  NaN/Inf:   {t.nonfinite} sample(s)"
        + (
            f" (first at sample {t.first_nonfinite}, channel {t.first_nonfinite_channel})"
            if t.nonfinite
            else ""
        ),
        f"  uniform:   {'yes' if t.uniform else 'no'}",
    ]
    lines += [f"  problem:   {p}" for p in t.problems()]
    if t.problems():
        lines.append("  (--fill interpolate mends these for analyses that need uniform samples)")
    lines += [f"note:      {n}" for n in rec.notes]
    return "\n".join(lines)


def _inventory_only(args: argparse.Namespace, error: Exception) -> int:
    """What an MDF file or CAN log holds when no channel of it is chosen (or can be)."""
    fmt = args.format or detect(args.file)
    if fmt == "mdf":
        from imunoise.io import mdf  # noqa: PLC0415

        inv = mdf.inventory(Path(args.file))
        lines = mdf.inventory_lines(inv)
    else:
        from imunoise.io import can  # noqa: PLC0415

        inv = can.inventory(Path(args.file), args.dbc)
        lines = can.inventory_lines(inv)
    print(f"file:      {args.file}\nformat:    {fmt}")
    print("\n".join(lines))
    print(f"channels:  none read: {error}")
    if args.json:
        write_json(args.json, {"source": str(args.file), "format": fmt, **inv})
        print(f"\nwrote {args.json}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Read the log and print what it holds; write JSON when asked."""
    chosen = args.columns or getattr(args, "signals", None)
    try:
        rec = read_log(args)
    except (MissingDataError, MixedRasterError) as e:
        if (
            chosen
            or args.format not in (None, "mdf", "can")
            or detect(args.file)
            not in (
                "mdf",
                "can",
            )
        ):
            raise
        return _inventory_only(args, e)
    print(describe(rec))
    if args.json:
        doc = rec.to_dict()
        doc["channels"] = channel_stats(rec)
        write_json(args.json, doc)
        print(f"\nwrote {args.json}")
    return 0
