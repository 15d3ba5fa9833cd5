"""``imunoise simulate``: a synthetic static IMU log with known noise terms.

Terms are given in the units of datasheets: gyro ARW in deg/sqrt(h), bias
instability in deg/h, rate random walk in deg/h/sqrt(h), quantization in
deg, rate ramp in deg/h/h; accelerometer VRW in m/s/sqrt(h), bias
instability in mg, acceleration random walk in m/s^2/sqrt(h). The log is
written in SI (rad/s, m/s^2), as CSV with a units row under the header or as
.npy (columns t, then the channels), so `imunoise analyze` reads it back
without being told the units.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from imunoise.cli.parser import summary
from imunoise.errors import InvalidParameterError
from imunoise.report.files import write_text
from imunoise.simulate import simulate

__all__ = ["add_parser", "run"]

_DEG = math.pi / 180.0


def add_parser(sub: Any) -> None:
    """Register ``simulate`` on the sub-command parser ``sub``."""
    p = sub.add_parser(
        "simulate",
        help=summary("simulate"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("out", type=Path, help="output file, .csv or .npy")
    p.add_argument("--duration", type=float, default=3600.0, help="seconds (default 3600)")
    p.add_argument("--rate", type=float, default=100.0, help="Hz (default 100)")
    p.add_argument(
        "--sensor",
        choices=("gyro", "accel", "imu"),
        default="gyro",
        help="three gyro axes, three accelerometer axes, or both (imu)",
    )
    p.add_argument("--arw", type=float, default=0.0, help="gyro ARW, deg/sqrt(h)")
    p.add_argument("--bias-instability", type=float, default=0.0, help="gyro B, deg/h")
    p.add_argument("--rrw", type=float, default=0.0, help="gyro RRW, deg/h/sqrt(h)")
    p.add_argument("--quantization", type=float, default=0.0, help="gyro Q, deg")
    p.add_argument("--rate-ramp", type=float, default=0.0, help="gyro R, deg/h/h")
    p.add_argument("--vrw", type=float, default=0.0, help="accelerometer VRW, m/s/sqrt(h)")
    p.add_argument("--accel-bias-instability", type=float, default=0.0, help="accelerometer B, mg")
    p.add_argument(
        "--accel-rrw",
        type=float,
        default=0.0,
        help="accelerometer acceleration random walk, m/s^2/sqrt(h)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Simulate and write the log."""
    suffix = args.out.suffix.lower()
    if suffix not in (".csv", ".npy"):
        raise InvalidParameterError(f"{args.out}: write .csv or .npy")
    cols: list[np.ndarray] = []
    names: list[str] = []
    units: list[str] = []
    if args.sensor in ("gyro", "imu"):
        g = simulate(
            args.duration,
            args.rate,
            arw=args.arw * _DEG / 60.0,
            bias_instability=args.bias_instability * _DEG / 3600.0,
            rrw=args.rrw * _DEG / 216000.0,
            quantization=args.quantization * _DEG,
            rate_ramp=args.rate_ramp * _DEG / 3600.0**2,
            channels=3,
            seed=args.seed,
        )
        cols += [g[:, i] for i in range(3)]
        names += ["gx", "gy", "gz"]
        units += ["rad/s"] * 3
    if args.sensor in ("accel", "imu"):
        a = simulate(
            args.duration,
            args.rate,
            arw=args.vrw / 60.0,
            bias_instability=args.accel_bias_instability * 9.80665e-3,
            rrw=args.accel_rrw / 60.0,
            channels=3,
            seed=args.seed + 1,
        )
        a[:, 2] -= 9.80665
        cols += [a[:, i] for i in range(3)]
        names += ["ax", "ay", "az"]
        units += ["m/s^2"] * 3
    t = np.arange(cols[0].size) / args.rate
    data = np.column_stack([t, *cols])
    if suffix == ".npy":
        tmp = args.out.with_name(f".{args.out.name}.tmp.npy")
        np.save(tmp, data)
        tmp.replace(args.out)
    else:
        lines = [",".join(["t", *names]), ",".join(["s", *units])]
        body = "\n".join(",".join(f"{v:.10g}" for v in row) for row in data)
        write_text(args.out, "\n".join(lines) + "\n" + body + "\n")
    print(
        f"wrote {args.out}: {data.shape[0]} samples of {', '.join(names)} "
        f"({', '.join(sorted(set(units)))}) at {args.rate:g} Hz",
        file=sys.stderr,
    )
    return 0
