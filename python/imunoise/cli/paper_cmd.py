"""``imunoise paper``: the study's experiments 1 and 2, its Table I beside ours.

Experiment 2 (static gyro, Table I): the study's AR(1) model fitted to a
static gyro (``--data FILE``, its gyro channels; by default the built-in
simulated gyro whose raw terms are the study's raw row), the Kalman,
adaptive Kalman and particle filters and two unit-gain baselines run on it,
and N and B of every output printed beside the study's published numbers,
with each filter's DC gain and the gain-normalised terms.

Experiment 1 (artificial): x(n) = 0.174 x(n-1) + w(n) observed in noise
(Q = R = 1), 100 points; KF and PF against the truth over ``--runs``
independent seeds (RMSE mean and 95 % interval, and the paired difference
PF - KF), and the particle-count sweep.

``--out DIR`` (default ./imunoise-paper) receives paper.json, report.md and
the plots. Experiment 3 (dynamic fidelity) is not built yet.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from imunoise import paper
from imunoise.cli.compare_cmd import check_options, format_table, write_outputs
from imunoise.cli.reader_options import add_reader_options, read_log
from imunoise.compare import ChannelComparison
from imunoise.errors import ImunoiseError, InputError, InvalidParameterError
from imunoise.file_analysis import log_data
from imunoise.report import compare_plots
from imunoise.report.files import write_json, write_text

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> None:
    """Register ``paper`` on the sub-command parser ``sub``."""
    p = sub.add_parser(
        "paper",
        help="the study's experiments: Table I beside ours, KF vs PF over Monte Carlo runs",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--data", help="a real static gyro log for experiment 2 (default: simulated)")
    add_reader_options(p)
    p.add_argument("--filters", default="kf,akf,pf,ma,iir", help="rows of Table I")
    p.add_argument("--model", choices=("study", "ml"), default="study")
    p.add_argument("--particles", type=int, default=1000, help="particle filter size (1000)")
    p.add_argument("--seed", type=int, default=0, help="seed of everything random (0)")
    p.add_argument("--ci", type=float, default=0.683, help="confidence level (0.683)")
    p.add_argument("--runs", type=int, default=200, help="Monte Carlo runs of experiment 1")
    p.add_argument(
        "--sweep",
        default="10,30,100,300,1000,3000",
        help="particle counts of the sweep (comma-separated)",
    )
    p.add_argument("--out", type=Path, default=Path("imunoise-paper"), help="report folder")
    p.set_defaults(run=run)


def _sweep(text: str) -> tuple[int, ...]:
    try:
        v = tuple(int(s) for s in text.split(",") if s.strip())
    except ValueError:
        v = ()
    if not v or min(v) < 1:
        raise InvalidParameterError(f"--sweep {text!r}: give particle counts >= 1 such as 10,100")
    return v


def _static(args: argparse.Namespace, filters: tuple[str, ...]) -> list[ChannelComparison]:
    if args.data is None:
        return [
            paper.static(
                filters=filters, particles=args.particles, seed=args.seed, model=args.model
            )
        ]
    data = log_data(read_log(args, args.data), args.data)
    gyros = [i for i, s in enumerate(data.sensors) if s == "gyro"]
    if not gyros:
        raise InputError(f"{args.data}: no gyro channel; experiment 2 needs a static gyro")
    out = []
    for i in gyros:
        name = data.names[i]
        try:
            out.append(
                paper.static(
                    data.values[:, i],
                    data.rate,
                    name=name,
                    filters=filters,
                    particles=args.particles,
                    seed=args.seed,
                    model=args.model,
                )
            )
        except ImunoiseError as e:
            raise type(e)(f"{args.data}: channel {name}: {e}") from None
    return out


def _table_one(c: ChannelComparison) -> str:
    lines = [
        f"Table I, {c.name}: ours beside Hu (2019) (N in deg/sqrt(h), B in deg/h)",
        (
            f"  {'row':<5}{'N ours':>9}{'N study':>9}{'B ours':>9}{'B study':>9}"
            f"{'DC gain':>9}{'N/g':>9}{'B/g':>9}"
        ),
    ]
    for k, r in c.rows.items():
        pub = paper.PUBLISHED.get(k, {})

        def f(v: float | None) -> str:
            return "-" if v is None else f"{v:.4g}"

        lines.append(
            f"  {k:<5}{f(r.N.value):>9}{f(pub.get('N')):>9}{f(r.B.value):>9}"
            f"{f(pub.get('B')):>9}{r.dc_gain:>9.4g}{f(r.N_norm.value):>9}{f(r.B_norm.value):>9}"
        )
    return "\n".join(lines)


def _conclusions(a: paper.Artificial, statics: list[ChannelComparison]) -> list[str]:
    """Sentences computed from the numbers of this run."""
    lo, hi = a.difference_ci
    out = [
        f"Experiment 1: over {a.runs} runs the Kalman filter's RMSE is {a.kf_rmse:.4g} "
        f"[{a.kf_rmse_ci[0]:.4g}, {a.kf_rmse_ci[1]:.4g}] and the particle filter's "
        f"({a.particles} particles) {a.pf_rmse:.4g} [{a.pf_rmse_ci[0]:.4g}, "
        f"{a.pf_rmse_ci[1]:.4g}], against a measurement noise std of {a.measurement_std:g}. "
        f"PF - KF = {a.difference:.3g} [{lo:.3g}, {hi:.3g}]: "
        + (
            (
                "the PF is worse than the KF beyond the Monte Carlo spread."
                if a.difference > 0
                else "the PF is better than the KF beyond the Monte Carlo spread."
            )
            if a.differ
            else "they do not differ beyond the Monte Carlo spread."
        )
    ]
    if len(a.sweep) >= 2:
        s0, s1 = a.sweep[0], a.sweep[-1]
        slope = np.log(s1.distance_to_kf / s0.distance_to_kf) / np.log(s1.particles / s0.particles)
        out.append(
            f"The PF's rms distance from the Kalman mean falls from {s0.distance_to_kf:.3g} "
            f"({s0.particles} particles) to {s1.distance_to_kf:.3g} ({s1.particles}): "
            f"log-log slope {slope:.3g} (N^-1/2 is -0.5)."
        )
    for c in statics:
        raw = c.rows["raw"]
        for k in ("kf", "pf"):
            if k not in c.rows or raw.N.value is None:
                continue
            r = c.rows[k]
            if r.N.value is None or r.N_norm.value is None:
                continue
            out.append(
                f"Experiment 2, {c.name}, {k}: N falls from {raw.N.value:.4g} to "
                f"{r.N.value:.4g} deg/sqrt(h) ({100 * (1 - r.N.value / raw.N.value):.3g} %); its "
                f"DC gain is {r.dc_gain:.4g}, and divided by it N is {r.N_norm.value:.4g} "
                f"({100 * (1 - r.N_norm.value / raw.N.value):.3g} % below raw)."
            )
    return out


def run(args: argparse.Namespace) -> int:
    """Run experiments 2 and 1, print Table I and the Monte Carlo figures, write the report."""
    filters = check_options(args)
    sweep = _sweep(args.sweep)
    if args.runs < 100:
        print(f"warning: --runs {args.runs}: fewer than 100 Monte Carlo runs", file=sys.stderr)
    if args.runs < 2:
        raise InvalidParameterError(f"--runs {args.runs}: give at least 2 (100 or more)")
    statics = _static(args, filters)
    for c in statics:
        print(format_table(c))
        print()
        print(_table_one(c))
        print()
    a = paper.artificial(runs=args.runs, particles=args.particles, sweep=sweep, seed=args.seed)
    conclusions = _conclusions(a, statics)
    print("\n".join(conclusions))
    source = str(args.data or "simulated gyro of Hu (2019) Table I (imunoise.study_gyro)")
    static_doc: dict[str, Any] = {
        "source": source,
        "channels": {c.name: c.to_dict() for c in statics},
        "published": paper.PUBLISHED,
    }
    doc: dict[str, Any] = {
        "artificial": a.to_dict(),
        "static": static_doc,
        "dynamic": None,
        "versions": paper.versions(),
        "seeds": {"static": args.seed, "artificial": args.seed, "particle_filter": args.seed},
        "conclusions": conclusions,
    }
    if len(statics) == 1:  # the flat form for the usual one-channel case
        one = static_doc["channels"][statics[0].name]
        static_doc.update({k: one[k] for k in ("table", "dc_gain", "normalised")})
    out: Path = args.out
    text = "\n\n".join(format_table(c) + "\n\n" + _table_one(c) for c in statics)
    written = write_outputs(out, statics, text, source=source)
    first = a.first
    n = np.arange(first["truth"].size, dtype=np.float64)
    written.append(
        compare_plots.traces(
            n,
            {"truth": first["truth"], "measured": first["z"], "KF": first["kf"], "PF": first["pf"]},
            out / "artificial_estimates.png",
            unit="",
            ylabel="x(n)",
            title="Experiment 1, run 0: estimates",
        )
    )
    written.append(
        compare_plots.traces(
            n,
            {"KF error": first["kf"] - first["truth"], "PF error": first["pf"] - first["truth"]},
            out / "artificial_errors.png",
            unit="",
            ylabel="estimate - truth",
            title="Experiment 1, run 0: errors",
        )
    )
    if a.sweep:
        written.append(
            compare_plots.sweep(
                np.array([s.particles for s in a.sweep], dtype=np.float64),
                np.array([s.pf_rmse for s in a.sweep]),
                np.array([s.pf_rmse_ci[0] for s in a.sweep]),
                np.array([s.pf_rmse_ci[1] for s in a.sweep]),
                out / "artificial_sweep.png",
                reference=a.kf_rmse,
                ylabel="RMSE against truth",
                title=f"Experiment 1: {a.runs} Monte Carlo runs",
            )
        )
    md = [
        "# imunoise paper: the study's experiments, reproduced",
        "",
        "## Conclusions (computed from this run)",
        "",
        *[f"- {s}" for s in conclusions],
        "",
        "## Experiment 2: Table I",
        "",
        "```",
        text,
        "```",
        "",
        *[f"![Allan]({c.name}_allan.png) ![traces]({c.name}_traces.png)" for c in statics],
        "",
        "## Experiment 1: artificial AR(1)",
        "",
        "![estimates](artificial_estimates.png) ![errors](artificial_errors.png)",
        "![sweep](artificial_sweep.png)" if a.sweep else "",
        "",
        "Experiment 3 (dynamic fidelity) is not built yet.",
        "",
    ]
    written.append(write_text(out / "report.md", "\n".join(md)))
    written.append(write_json(out / "paper.json", doc))
    print(f"\nwrote {out / 'report.md'}, {out / 'paper.json'} and {len(written) - 2} more files")
    return 0
