"""``imunoise compare``: the study's table of noise terms before and after filtering, made fair.

For each gyro or accelerometer channel of a static log (in SI, mean
removed) it fits the study's AR(1) noise model (``--model study``: AR(1)
by least squares, R = Q; ``--model ml``: joint ML fit of the AR(1) state
and the measurement noise), runs the filters (``--filters``, default
kf,akf,pf,ma,iir), and prints angle random walk N and bias instability B
(IEEE 952, from the overlapping Allan deviation) of the raw log and of each
output, with intervals; each filter's DC gain; and the terms of each output
divided by its DC gain.

What the Kalman and particle filters output here is their estimate of the
AR(1) *noise* state, a low-pass copy of the log whose DC gain is below 1:
part of any drop in N and B is the output being scaled down, which the
gain-normalised columns undo. ``ma`` and ``iir`` are a moving average and
a first-order IIR of the Kalman filter's bandwidth with DC gain 1, as
baselines. ``--out DIR`` writes the Allan plot of all rows (the study's
Fig. 9), raw vs filtered traces (Fig. 8) and a Markdown table; ``--json``
every figure.
"""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from imunoise.cli.parser import summary
from imunoise.cli.paths import out_dir
from imunoise.cli.reader_options import add_reader_options, read_log
from imunoise.compare import FILTERS, MODELS, ChannelComparison, compare_channel
from imunoise.errors import ImunoiseError, InvalidParameterError
from imunoise.file_analysis import log_data
from imunoise.report import compare_plots
from imunoise.report.files import write_json, write_text

__all__ = ["add_parser", "format_table", "parse_filters", "run", "write_outputs"]

_DEG = 180.0 / math.pi


def add_parser(sub: Any) -> None:
    """Register ``compare`` on the sub-command parser ``sub``."""
    p = sub.add_parser(
        "compare",
        help=summary("compare"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", help="a static log (any format imunoise read takes)")
    add_reader_options(p)
    add_compare_options(p)
    p.add_argument("--json", type=Path, help="write every figure as JSON here")
    p.add_argument("--out", type=out_dir, help="write plots and a Markdown table into this folder")
    p.set_defaults(run=run)


def add_compare_options(p: Any) -> None:
    """``--filters``, ``--model``, ``--particles``, ``--seed``, ``--ci`` (shared with paper)."""
    p.add_argument(
        "--filters",
        default=",".join(FILTERS),
        help=f"comma-separated rows to run, from {','.join(FILTERS)} (default: all)",
    )
    p.add_argument("--model", choices=MODELS, default="study", help="how to fit the AR(1) model")
    p.add_argument("--particles", type=int, default=1000, help="particle filter size (1000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the particle filter (0)")
    p.add_argument("--ci", type=float, default=0.683, help="confidence level (0.683)")


def parse_filters(text: str) -> tuple[str, ...]:
    """``"kf,pf"`` to ``("kf", "pf")``, checked against :data:`imunoise.compare.FILTERS`."""
    names = tuple(s for s in re.split(r"\s*,\s*", text.strip()) if s)
    bad = [n for n in names if n not in FILTERS]
    if not names or bad:
        raise InvalidParameterError(
            f"--filters {text!r}: give a comma-separated list from {','.join(FILTERS)}"
        )
    return names


def check_options(args: argparse.Namespace) -> tuple[str, ...]:
    """Check the shared options before any work; the parsed filter list."""
    filters = parse_filters(args.filters)
    if args.particles < 1:
        raise InvalidParameterError(f"--particles {args.particles}: give a number >= 1")
    if args.seed < 0:
        raise InvalidParameterError(f"--seed {args.seed}: give a non-negative integer")
    if not 0.0 < args.ci < 1.0:
        raise InvalidParameterError(f"--ci {args.ci}: give a level in (0, 1)")
    return filters


def _v(x: float | None) -> str:
    return "-" if x is None else f"{x:.4g}"


def _ci(c: tuple[float, float] | None) -> str:
    return "" if c is None else f"[{c[0]:.4g}, {c[1]:.4g}]"


def format_table(c: ChannelComparison) -> str:
    """The channel's table as text (units in the header)."""
    r0 = c.rows["raw"]
    nu, bu = r0.N.unit, r0.B.unit
    m = c.model
    lines = [
        (
            f"{c.name} ({c.sensor}), {c.n} samples at {c.rate:g} Hz; model {c.model_method}: "
            f"A = {float(m.A[0, 0]):.4g}, Q = {float(m.Q[0, 0]):.4g}, "
            f"R = {float(m.R[0, 0]):.4g} (SI unit)^2 per sample (discrete); steady-state "
            f"Kalman gain {c.bandwidth.gain:.4g}, pole {c.bandwidth.pole:.4g}"
        ),
        (
            f"  {'row':<5}{'N [' + nu + ']':>18} {'interval':<22}{'B [' + bu + ']':>14} "
            f"{'interval':<22}{'DC gain':>9}{'N/g':>10}{'B/g':>10}"
        ),
    ]
    for k, r in c.rows.items():
        lines.append(
            f"  {k:<5}{_v(r.N.value):>18} {_ci(r.N.ci):<22}{_v(r.B.value):>14} "
            f"{_ci(r.B.ci):<22}{r.dc_gain:>9.4g}{_v(r.N_norm.value):>10}{_v(r.B_norm.value):>10}"
        )
    lines.append(f"  intervals: {100 * c.ci:.3g} %; N/g, B/g: output divided by its DC gain")
    lines += [f"  note: {n}" for n in c.notes]
    return "\n".join(lines)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name)


def write_outputs(
    out: Path, comparisons: list[ChannelComparison], text: str, *, source: str
) -> list[Path]:
    """Plots (Allan of every row, traces) and ``compare.md`` for each channel in ``out``."""
    written: list[Path] = []
    parts = [f"# imunoise compare: {source}", "", "```", text, "```", ""]
    for c in comparisons:
        base = _safe(c.name)
        gyro = c.sensor == "gyro"
        scale, unit = (_DEG * 3600.0, "deg/h") if gyro else (1.0, "m/s^2")
        written.append(
            compare_plots.allan_curves(
                {k: r.allan for k, r in c.rows.items()},
                out / f"{base}_allan.png",
                unit=unit,
                scale=scale,
                title=f"{c.name}: Allan deviation, raw and filtered",
            )
        )
        n = min(c.n, int(10 * c.rate))
        t = np.arange(n) / c.rate
        tscale, tunit = (_DEG, "deg/s") if gyro else (1.0, "m/s^2")
        written.append(
            compare_plots.traces(
                t,
                {k: r.y[:n] * tscale for k, r in c.rows.items()},
                out / f"{base}_traces.png",
                unit=tunit,
                title=f"{c.name}: first {n / c.rate:g} s, raw and filtered",
            )
        )
        parts += [
            f"## {c.name}",
            "",
            f"![Allan deviation]({base}_allan.png)",
            f"![traces]({base}_traces.png)",
            "",
        ]
    written.append(write_text(out / "compare.md", "\n".join(parts)))
    return written


def run(args: argparse.Namespace) -> int:
    """Compare every channel; print the tables; write what was asked for."""
    filters = check_options(args)
    data = log_data(read_log(args), args.file)
    comparisons = []
    for i, (name, sensor) in enumerate(zip(data.names, data.sensors, strict=True)):
        try:
            comparisons.append(
                compare_channel(
                    data.values[:, i],
                    data.rate,
                    name=name,
                    sensor=sensor,
                    filters=filters,
                    model=args.model,
                    particles=args.particles,
                    seed=args.seed,
                    ci=args.ci,
                )
            )
        except ImunoiseError as e:
            raise type(e)(f"{args.file}: channel {name}: {e}") from None
    text = "\n\n".join(format_table(c) for c in comparisons)
    print(text)
    # Everything is computed before anything is written.
    if args.out:
        for p in write_outputs(args.out, comparisons, text, source=str(args.file)):
            print(f"wrote {p}")
    if args.json:
        write_json(
            args.json,
            {"source": str(args.file), "channels": {c.name: c.to_dict() for c in comparisons}},
        )
        print(f"wrote {args.json}")
    return 0
