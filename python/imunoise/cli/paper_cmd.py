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

Experiment 3 (dynamic fidelity, beyond the study): sines of 0.1-10 Hz,
steps and a ramp of angular rate under experiment 2's noise; each filter's
measured gain and phase per frequency, step gain, rise and settling, ramp
lag and RMSE against the true rate, for the study's noise-state filters
and a Kalman filter whose state includes the rate (imunoise.dynamic).

``--out DIR`` (default ./imunoise-paper) receives paper.json, report.html
(self-contained, figures embedded as base64), report.md (figures as PNG
files beside it) and the plots; the report's conclusions are computed from
the numbers of paper.json.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from imunoise import dynamic, paper
from imunoise.cli.compare_cmd import check_options, format_table, write_outputs
from imunoise.cli.parser import summary
from imunoise.cli.paths import out_dir
from imunoise.cli.reader_options import add_reader_options, read_log
from imunoise.compare import ChannelComparison
from imunoise.errors import ImunoiseError, InputError, InvalidParameterError, TooShortError
from imunoise.file_analysis import log_data
from imunoise.report import compare_plots, paper_report
from imunoise.report.files import write_json, write_text

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> None:
    """Register ``paper`` on the sub-command parser ``sub``."""
    p = sub.add_parser(
        "paper",
        help=summary("paper"),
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
    p.add_argument("--out", type=out_dir, default="imunoise-paper", help="report folder")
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


def _dynamic(
    args: argparse.Namespace, filters: tuple[str, ...], statics: list[ChannelComparison]
) -> dynamic.Dynamic | str:
    """Experiment 3 under experiment 2's noise; a reason string where it cannot run."""
    rows = ("raw", *filters, "kf_rate")
    noise = None if args.data is None else statics[0].rows["raw"].y
    rate = 100.0 if args.data is None else statics[0].rate
    try:
        return dynamic.dynamic(noise, rate, rows=rows, particles=args.particles, seed=args.seed)
    except (TooShortError, InvalidParameterError) as e:
        return f"Experiment 3 not run on {statics[0].name}: {e}"


def _figures(out: Path, a: paper.Artificial, dyn: dynamic.Dynamic | str) -> dict[str, list[str]]:
    """Write experiment 1's and 3's PNGs into ``out``; their file names by section."""
    first = a.first
    n = np.arange(first["truth"].size, dtype=np.float64)
    names = {"artificial": ["artificial_estimates.png", "artificial_errors.png"], "dynamic": []}
    compare_plots.traces(
        n,
        {"truth": first["truth"], "measured": first["z"], "KF": first["kf"], "PF": first["pf"]},
        out / names["artificial"][0],
        unit="",
        ylabel="x(n)",
        title="Experiment 1, run 0: estimates",
    )
    compare_plots.traces(
        n,
        {"KF error": first["kf"] - first["truth"], "PF error": first["pf"] - first["truth"]},
        out / names["artificial"][1],
        unit="",
        ylabel="estimate - truth",
        title="Experiment 1, run 0: errors",
    )
    if a.sweep:
        names["artificial"].append("artificial_sweep.png")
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
    if isinstance(dyn, dynamic.Dynamic):
        f = np.asarray(dyn.frequencies)
        compare_plots.bode(
            f,
            {k: (np.asarray(r.gain), np.asarray(r.phase_deg)) for k, r in dyn.rows.items()},
            {
                k: (np.asarray(r.analytic_gain), np.asarray(r.analytic_phase_deg))
                for k, r in dyn.rows.items()
                if r.analytic_gain is not None and r.analytic_phase_deg is not None
            },
            out / "dynamic_bode.png",
            title="Experiment 3: gain and phase (markers measured, lines analytic)",
        )
        tr = dyn.traces
        compare_plots.traces(
            tr["t"],
            {k: v for k, v in tr.items() if k != "t"},
            out / "dynamic_step.png",
            unit="deg/s",
            title="Experiment 3: one square-wave cycle under the static noise",
        )
        names["dynamic"] = ["dynamic_bode.png", "dynamic_step.png"]
    return names


def run(args: argparse.Namespace) -> int:
    """Run experiments 2, 1 and 3; print Table I and the conclusions; write the report."""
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
    dyn = _dynamic(args, filters, statics)
    source = str(args.data or "simulated gyro of Hu (2019) Table I (imunoise.study_gyro)")
    static_doc: dict[str, Any] = {
        "source": source,
        "channels": {c.name: c.to_dict() for c in statics},
        "published": paper.PUBLISHED,
    }
    doc: dict[str, Any] = {
        "artificial": a.to_dict(),
        "static": static_doc,
        "dynamic": dyn.to_dict() if isinstance(dyn, dynamic.Dynamic) else {"skipped": dyn},
        "versions": paper.versions(),
        "seeds": {
            "static": args.seed,
            "artificial": args.seed,
            "particle_filter": args.seed,
            "dynamic": args.seed,
        },
        "texts": paper_report.TEXTS,
    }
    if len(statics) == 1:  # the flat form for the usual one-channel case
        one = static_doc["channels"][statics[0].name]
        static_doc.update({k: one[k] for k in ("table", "dc_gain", "normalised")})
    sentences, derived = paper_report.conclusions(doc)
    doc["conclusions"] = [s for _, s in sentences]
    doc["derived"] = derived
    print("\n".join(doc["conclusions"]))
    out: Path = args.out
    text = "\n\n".join(format_table(c) + "\n\n" + _table_one(c) for c in statics)
    written = write_outputs(out, statics, text, source=source)
    figures = _figures(out, a, dyn)
    figures["static"] = [p.name for p in written if p.suffix == ".png"]
    bl = paper_report.blocks(doc, figures)
    write_text(out / "report.md", paper_report.markdown(bl))
    write_text(out / "report.html", paper_report.html(bl, out))
    write_json(out / "paper.json", doc)
    print(
        f"\nwrote {out / 'report.html'} (self-contained: figures embedded), "
        f"{out / 'report.md'} (figures beside it) and {out / 'paper.json'}"
    )
    return 0
