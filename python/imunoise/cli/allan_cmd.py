"""``imunoise allan``: the Allan deviation of a log, with confidence intervals.

A log is read with the shared reader options (see ``imunoise info``) and
must be uniform: gaps, repeated or backward timestamps, jitter and NaN/Inf
samples are refused, naming the first; ``--fill interpolate`` mends them.
Deviations are printed in the channels' SI units (rad/s, m/s^2).

Without a file it analyses the built-in simulated gyro of the study (Hu
2019: 0.5 h at 100 Hz, ARW 1.426 deg/sqrt(h), bias instability 16.726 deg/h).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from imunoise.allan import KINDS, AllanResult, allan
from imunoise.cli.parser import summary
from imunoise.cli.reader_options import add_reader_options, read_log
from imunoise.errors import InvalidParameterError
from imunoise.report.files import write_json
from imunoise.simulate import study_gyro

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> None:
    """Register ``allan`` on the sub-command parser ``sub``."""
    p = sub.add_parser(
        "allan",
        help=summary("allan"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "file",
        nargs="?",
        help="the log (CSV, .npy/.npz, .mat, Parquet, ROS bag, .ulg, .rda; see imunoise info); "
        "omit for the built-in simulated gyro",
    )
    add_reader_options(p)
    p.add_argument("--kind", default="overlapping", choices=KINDS)
    p.add_argument("--taus", default="log", help="octave, decade, log, all, or comma-separated s")
    p.add_argument("--input", default="rate", choices=("rate", "angle"))
    p.add_argument("--ci", type=float, default=0.683, help="confidence level (default 0.683)")
    p.add_argument("--noise", default="auto", help="noise type for the intervals (default auto)")
    p.add_argument("--seed", type=int, default=0, help="seed of the simulated gyro")
    p.add_argument("--json", type=Path, help="also write the result as JSON here")
    p.set_defaults(run=run)


def _taus(text: str) -> str | list[float]:
    if text in ("octave", "decade", "log", "all"):
        return text
    try:
        return [float(t) for t in text.split(",")]
    except ValueError:
        raise InvalidParameterError(
            f"--taus {text!r}: give octave, decade, log, all, or seconds like 0.1,1,10"
        ) from None


def _noise(text: str) -> int | str | None:
    if text == "auto":
        return None
    try:
        return int(text)
    except ValueError:
        return text


_DEV_NAMES = {
    "standard": "ADEV",
    "overlapping": "OADEV",
    "modified": "MDEV",
    "time": "TDEV",
    "hadamard": "HDEV",
    "overlapping_hadamard": "OHDEV",
    "total": "TOTDEV",
}


def _fmt(v: float) -> str:
    return f"{v:11.4e}" if math.isfinite(v) else f"{'-':>11}"


def _table(name: str, r: AllanResult, unit: str) -> str:
    dev = _DEV_NAMES[r.kind]
    u = f"{unit}*s" if r.kind == "time" else unit
    interval = "no confidence interval" if r.ci is None else f"{r.ci:g} confidence interval"
    head = (
        f"{name}: {dev} ({r.kind}), {r.input} input at {r.rate:g} Hz, {interval}",
        (
            f"{'tau [s]':>11} {'m':>9} {'n':>10} {dev + ' [' + u + ']':>16} "
            f"{'low':>11} {'high':>11} {'edf':>9} {'alpha':>5}"
        ),
    )
    rows = (
        f"{r.tau[i]:11.4g} {r.m[i]:9d} {r.n[i]:10d} {r.adev[i]:16.6e} "
        f"{_fmt(r.ci_low[i])} {_fmt(r.ci_high[i])} {r.edf[i]:9.1f} {r.alpha[i]:5d}"
        for i in range(len(r))
    )
    return "\n".join((*head, *rows))


def run(args: argparse.Namespace) -> int:
    """Compute and print the Allan deviation; write JSON when asked."""
    if args.file is None:
        rate = 100.0 if args.rate is None else args.rate
        data: npt.NDArray[np.float64] = study_gyro(seed=args.seed)
        units = ["deg/s"]
        names = ["simulated gyro (ARW 1.426 deg/sqrt(h), B 16.726 deg/h, 0.5 h at 100 Hz)"]
        if rate != 100.0:
            raise InvalidParameterError("the simulated gyro is sampled at 100 Hz; drop --rate")
    else:
        rec = read_log(args)
        rec.require_uniform("Allan analysis")
        rate = rec.rate
        data = np.asarray(rec.values)
        units = [c.unit or "input unit" for c in rec.channels]
        names = [f"{args.file} {c.name}" for c in rec.channels]
    out = allan(
        data,
        rate,
        kind=args.kind,
        taus=_taus(args.taus),
        input=args.input,
        ci=args.ci,
        noise=_noise(args.noise),
    )
    results = [out] if isinstance(out, AllanResult) else list(out)
    print("\n\n".join(_table(n, r, u) for n, r, u in zip(names, results, units, strict=True)))
    if args.json:
        write_json(
            args.json,
            {
                "unit": units[0] if len(set(units)) == 1 else None,
                "channels": {
                    n: {**r.to_dict(), "unit": u}
                    for n, r, u in zip(names, results, units, strict=True)
                },
            },
        )
        print(f"\nwrote {args.json}")
    return 0
