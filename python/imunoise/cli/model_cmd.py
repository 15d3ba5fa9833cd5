"""``imunoise model``: the study's identification steps, channel by channel.

For each channel of the log (in SI units: rad/s, m/s^2) it removes
outliers (3-sigma rule iterated, or median/MAD), the bias and a trend
(polynomial order by BIC, or exponential), tests for periodic lines
(periodogram and Fisher's g) and removes them (D-order differencing at the
period, the study's way, or regression/notch), tests stationarity (ADF and
KPSS; a unit root is differenced), normality and whiteness, chooses the AR
order (PACF cut-off, the study's way; BIC beside it), fits AR(p), searches
ARMA(p, q), and builds the filter's state space: by default the joint
maximum-likelihood fit of the AR state and the measurement noise (with
standard errors; an AR(``--ml-order``) state, default 1 like the study's);
``--state-space study`` takes A and Q from the AR(p) fit and R from ``--r``
(default R = Q, the study's tuning). A plain AR fit of the measured signal
underestimates the state's A when the sensor adds white noise (see
:mod:`imunoise.timeseries`).

The costly maximum-likelihood steps (ADF/KPSS, the ARMA search, the state
space fit) use the first ``--max-samples`` samples of the cleaned series;
the rest use all of it. ``--json PATH`` writes every figure; ``--out DIR``
writes a Markdown report with the signal/trend, periodogram and ACF/PACF
plots of each channel.
"""

from __future__ import annotations

import argparse
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from imunoise import diagnostics, preprocess, timeseries
from imunoise.cli.parser import summary
from imunoise.cli.paths import out_dir
from imunoise.cli.reader_options import add_reader_options, read_log
from imunoise.errors import ImunoiseError, InvalidParameterError
from imunoise.report.files import write_json, write_text

if TYPE_CHECKING:
    from imunoise._series import Vector
    from imunoise.recording import Recording

__all__ = ["ChannelModel", "add_parser", "load", "model_channel", "run"]


def add_parser(sub: Any) -> None:
    """Register ``model`` on the sub-command parser ``sub``."""
    p = sub.add_parser(
        "model",
        help=summary("model"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", help="the log (CSV, .npy/.npz, .mat, Parquet, ROS bag, .ulg, .rda)")
    add_reader_options(p)
    p.add_argument("--channel", action="append", help="channel(s) to model, e.g. gx (default: all)")
    p.add_argument(
        "--first", type=int, help="model only the first N samples (a quick look at a long log)"
    )
    g = p.add_argument_group("preprocessing")
    g.add_argument("--outliers", default="sigma", choices=("sigma", "mad", "none"))
    g.add_argument("--k", type=float, default=3.0, help="outlier threshold in scales (3)")
    g.add_argument("--replace", default="interpolate", choices=("interpolate", "drop"))
    g.add_argument("--bias", default="mean", choices=("mean", "median"))
    g.add_argument(
        "--trend", default="polynomial", choices=("polynomial", "exponential", "auto", "none")
    )
    g.add_argument("--max-trend-order", type=int, default=5)
    g.add_argument(
        "--periodic",
        default="difference",
        choices=("difference", "regression", "notch", "none"),
        help="how to remove significant periodic lines (none: test only)",
    )
    g.add_argument("--seasonal-order", type=int, default=1, help="D of (1 - B^s)^D (1)")
    g.add_argument(
        "--difference",
        default="auto",
        choices=("auto", "0", "1", "2"),
        help="difference the series: auto = once when ADF/KPSS find a unit root",
    )
    m = p.add_argument_group("modelling")
    m.add_argument("--alpha", type=float, default=0.05, help="level of every test (0.05)")
    m.add_argument("--max-lag", type=int, default=40, help="lags of the ACF/PACF (40)")
    m.add_argument(
        "--ar-order",
        default="pacf",
        help="pacf (the study's cut-off), aic, bic, or a number (default pacf)",
    )
    m.add_argument("--max-ar-order", type=int, default=20, help="highest order AIC/BIC try")
    m.add_argument(
        "--arma-max", default="2,2", help="largest p,q of the ARMA search (0,0: no search)"
    )
    m.add_argument("--state-space", default="ml", choices=("ml", "study"))
    m.add_argument(
        "--ml-order",
        type=int,
        default=1,
        help="AR order of the state in the ML fit (1: the study's scalar state)",
    )
    m.add_argument(
        "--r",
        type=float,
        help="measurement variance R for --state-space study, (SI unit)^2 (default: R = Q)",
    )
    m.add_argument(
        "--max-samples",
        type=int,
        default=50_000,
        help="samples used by ADF/KPSS, the ARMA search and the ML fit (50000; 0: all)",
    )
    p.add_argument("--json", type=Path, help="write every figure as JSON here")
    p.add_argument("--out", type=out_dir, help="write a report with plots into this folder")
    p.set_defaults(run=run)


@dataclass(frozen=True)
class ChannelModel:
    """Everything found for one channel (``to_dict`` is the JSON of the command)."""

    name: str
    unit: str
    n: int
    steps: tuple[preprocess.Step, ...]
    periodicity: preprocess.Periodicity
    stationarity: diagnostics.StationarityResult
    stationarity_before_difference: diagnostics.StationarityResult | None
    normality: diagnostics.NormalityResult
    ljung_box: diagnostics.TestResult
    orders: dict[str, int]
    ar: timeseries.ArFit
    residuals: timeseries.ResidualDiagnostics
    arma: timeseries.ArmaSearch | None
    state_space_method: str
    state_space: Any
    ml: timeseries.NoisyArFit | None
    samples_used: int
    notes: tuple[str, ...]
    plot: dict[str, Any] = field(repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """The channel's entry of ``--json``."""
        tests: dict[str, Any] = {
            "adf": self.stationarity.adf.to_dict(),
            "kpss": self.stationarity.kpss.to_dict(),
            "stationarity": {
                "verdict": self.stationarity.verdict,
                "meaning": self.stationarity.meaning,
            },
            "normality": self.normality.to_dict(),
            "periodicity": self.periodicity.to_dict(),
            "ljung_box": self.ljung_box.to_dict(),
        }
        if self.stationarity_before_difference is not None:
            tests["stationarity_before_difference"] = self.stationarity_before_difference.to_dict()
        ar = self.ar.to_dict()
        ar["orders"] = self.orders
        ar["residuals"] = self.residuals.to_dict()
        ss = self.state_space.to_dict()
        ss["method"] = self.state_space_method
        if self.ml is not None:
            ss["ml_fit"] = self.ml.to_dict()
        return {
            "unit": self.unit,
            "n": self.n,
            "samples_used_for_ml": self.samples_used,
            "preprocessing": [s.to_dict() for s in self.steps],
            "tests": tests,
            "ar": ar,
            "arma": None if self.arma is None else self.arma.to_dict(),
            "state_space": ss,
            "notes": list(self.notes),
        }


def _arma_max(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*,\s*(\d+)\s*", text)
    if not m:
        raise InvalidParameterError(f"--arma-max {text!r}: give P,Q such as 2,2 (0,0: no search)")
    return int(m.group(1)), int(m.group(2))


def _ar_order_choice(text: str) -> str | int:
    if text in ("pacf", "aic", "bic"):
        return text
    try:
        v = int(text)
    except ValueError:
        raise InvalidParameterError(
            f"--ar-order {text!r}: give pacf, aic, bic or a whole number"
        ) from None
    if v < 0:
        raise InvalidParameterError(f"--ar-order {v}: the order must be >= 0")
    return v


def model_channel(  # noqa: C901, PLR0912, PLR0915 (the study's steps, in order)
    name: str, x: Vector, rate: float, unit: str, args: argparse.Namespace
) -> ChannelModel:
    """Walk the steps for one channel with the command's options."""
    steps: list[preprocess.Step] = []
    notes: list[str] = []
    raw = x
    y = x
    if args.outliers != "none":
        y, out = preprocess.remove_outliers(y, method=args.outliers, k=args.k, replace=args.replace)
        steps.append(out)
    y, bias = preprocess.remove_bias(y, method=args.bias, unit=unit)
    steps.append(bias)
    trend = np.full(y.size, bias.value)
    if args.trend != "none":
        y, tr = preprocess.detrend(y, rate, model=args.trend, max_order=args.max_trend_order)
        steps.append(tr)
        trend = trend + tr.trend
    cleaned_for_plot = y
    found = preprocess.find_periodicity(y, rate, alpha=args.alpha)
    if args.periodic != "none" and found.significant:
        y, per = preprocess.remove_periodicity(
            y, rate, method=args.periodic, order=args.seasonal_order, test=found
        )
        steps.append(per)
        if args.periodic == "difference":
            notes.append(
                "seasonal differencing doubles the white-noise variance and leaves a unit root "
                "at the seasonal lag; --periodic regression keeps the noise as it is"
            )
    cap = y.size if args.max_samples <= 0 else min(args.max_samples, y.size)
    stat = diagnostics.stationarity(y[:cap], alpha=args.alpha)
    before = None
    d = args.difference
    order = (
        0 if d == "0" else int(d) if d in ("1", "2") else (1 if stat.verdict == "unit root" else 0)
    )
    if order:
        before = stat
        y, diff = preprocess.difference(y, order=order)
        steps.append(diff)
        cap = min(cap, y.size)
        stat = diagnostics.stationarity(y[:cap], alpha=args.alpha)
    norm = diagnostics.normality(y, alpha=args.alpha)
    max_lag = min(args.max_lag, y.size // 2 - 1)
    lb = diagnostics.ljung_box(y, lags=min(20, max_lag), alpha=args.alpha)
    acf = timeseries.acf(y, nlags=max_lag, alpha=args.alpha)
    pacf = timeseries.pacf(y, nlags=max_lag, alpha=args.alpha)
    by_pacf = timeseries.ar_order_pacf(y, max_lag=max_lag, alpha=args.alpha)
    choice = _ar_order_choice(args.ar_order)
    ic_name = choice if choice in ("aic", "bic") else "bic"
    by_ic = timeseries.ar_order_ic(
        y, max_lag=min(args.max_ar_order, max_lag), criterion=str(ic_name)
    )
    orders = {"pacf_cutoff": by_pacf.order, str(ic_name): by_ic.order}
    if choice == "pacf":
        p, how = by_pacf.order, "pacf_cutoff"
    elif isinstance(choice, int):
        p, how = choice, "given"
    else:
        p, how = by_ic.order, str(choice)
    ar = timeseries.fit_ar(y, p, criterion=how)
    resid = timeseries.residual_diagnostics(
        ar.residuals, model_df=p, lags=max(min(20, max_lag), p + 1)
    )
    pmax, qmax = _arma_max(args.arma_max)
    arma = None
    if pmax + qmax > 0:
        arma = timeseries.select_arma(y[:cap], max_p=pmax, max_q=qmax, criterion="bic")
    ml = None
    if args.state_space == "ml":
        ml = timeseries.fit_ar_noise(y[:cap], args.ml_order)
        model = ml.state_space()
        if not ml.converged:
            notes.append("the ML fit of AR state + measurement noise did not converge")
    else:
        r = ar.noise_variance if args.r is None else float(args.r)
        if args.r is None:
            notes.append("R was not measured: set equal to Q (the study's tuning); pass --r")
        model = ar.state_space(r)
    return ChannelModel(
        name=name,
        unit=unit,
        n=int(raw.size),
        steps=tuple(steps),
        periodicity=found,
        stationarity=stat,
        stationarity_before_difference=before,
        normality=norm,
        ljung_box=lb,
        orders=orders,
        ar=ar,
        residuals=resid,
        arma=arma,
        state_space_method=args.state_space,
        state_space=model,
        ml=ml,
        samples_used=cap,
        notes=tuple(notes),
        plot={
            "raw": raw,
            "trend": trend,
            "cleaned": cleaned_for_plot,
            "acf": acf,
            "pacf": pacf,
        },
    )


def _g(v: float) -> str:
    return f"{v:.4g}" if math.isfinite(v) else "-"


def _describe(c: ChannelModel, rate: float) -> str:  # noqa: C901 (one line per step)
    u = c.unit
    lines = [f"{c.name} [{u}], {c.n} samples at {rate:g} Hz"]
    for s in c.steps:
        if isinstance(s, preprocess.OutlierStep):
            lines.append(
                f"  outliers      {s.method} rule, k = {s.k:g}: {s.n_flagged} flagged "
                f"({100 * s.n_flagged / s.n_in:.3g} %) in {s.iterations} passes, {s.replace}d"
            )
        elif isinstance(s, preprocess.BiasStep):
            lines.append(f"  bias          {s.method} {s.value:.6g} {u} removed")
        elif isinstance(s, preprocess.TrendStep):
            if s.model == "polynomial":
                per = ("", "/s", *(f"/s^{j}" for j in range(2, s.order + 1)))
                terms = ", ".join(
                    f"c{j} = {s.parameters[f'c{j}']:.4g} +- {s.stderr[f'c{j}']:.2g} {u}{per[j]}"
                    for j in range(s.order + 1)
                )
                lines.append(f"  trend         polynomial, order {s.order} by BIC: {terms}")
            else:
                pr, se = s.parameters, s.stderr
                lines.append(
                    f"  trend         exponential a + b exp(-t/tau): a = {pr['a']:.4g} {u}, "
                    f"b = {pr['b']:.4g} {u}, tau = {pr['tau_s']:.4g} +- {se['tau_s']:.2g} s"
                )
        elif isinstance(s, preprocess.PeriodicityStep):
            how = (
                f"differencing (1 - B^s)^{s.order} at s = {list(s.lags_samples)} samples"
                if s.method == "difference"
                else s.method
            )
            lines.append(f"  periodic      removed by {how}; {c.n - s.n_out} samples fewer")
        elif isinstance(s, preprocess.DifferenceStep):
            lines.append(f"  difference    order {s.order} (unit root found)")
    top = c.periodicity.lines[0]
    verdict = "significant" if top.significant else "not significant"
    lines.append(
        f"  periodicity   strongest line {_g(top.period_s)} s ({_g(top.frequency_hz)} Hz, "
        f"amplitude {top.amplitude:.3g} {u}), Fisher g p = {top.pvalue:.3g}: {verdict}"
    )
    st = c.stationarity
    lines.append(
        f"  stationarity  ADF {st.adf.statistic:.4g} (p = {st.adf.pvalue:.3g}), KPSS "
        f"{st.kpss.statistic:.4g} (p = {st.kpss.pvalue:.3g}"
        f"{' ' + st.kpss.details['pvalue_bound'] if st.kpss.details.get('pvalue_bound') else ''}"
        f"): {st.verdict}"
    )
    nm = c.normality
    lines.append(
        f"  normality     JB p = {nm.jarque_bera.pvalue:.3g}, D'Agostino p = "
        f"{nm.dagostino.pvalue:.3g}, AD p = {nm.anderson_darling.pvalue:.3g}; skewness "
        f"{nm.skewness:.3g}, excess kurtosis {nm.excess_kurtosis:.3g}"
    )
    if nm.warning:
        lines.append(f"                ({nm.warning})")
    lb = c.ljung_box
    lines.append(
        f"  whiteness     Ljung-Box({lb.details['lags']}) Q = {lb.statistic:.4g}, "
        f"p = {lb.pvalue:.3g}: {'not white' if lb.reject else 'white'}"
    )
    lines.append(
        "  AR order      "
        + ", ".join(f"{k} {v}" for k, v in c.orders.items())
        + f" -> {c.ar.order} ({c.ar.criterion})"
    )
    coef = ", ".join(
        f"phi{j + 1} = {v:.4f} +- {e:.4f}"
        for j, (v, e) in enumerate(zip(c.ar.coefficients, c.ar.stderr, strict=True))
    )
    lines.append(
        f"  AR({c.ar.order})         {coef or 'white noise'}; noise variance "
        f"{c.ar.noise_variance:.4g} ({u})^2 per sample (discrete)"
    )
    rl = c.residuals.ljung_box
    white = "white" if c.residuals.white else "not white"
    lines.append(f"  residuals     Ljung-Box p = {rl.pvalue:.3g}: {white}")
    if c.arma is not None:
        b = c.arma.best
        lines.append(
            f"  ARMA          best ({b.p}, {b.q}) by BIC on {c.samples_used} samples: "
            f"ar = {[round(v, 4) for v in b.ar]}, ma = {[round(v, 4) for v in b.ma]}, "
            f"sigma2 = {b.sigma2:.4g} ({u})^2"
        )
    m = c.state_space
    a_row = ", ".join(f"{v:.4g}" for v in m.A[0])
    if c.ml is not None:
        ml = c.ml
        lines.append(
            f"  state space   joint ML on {c.samples_used} samples: A[0] = [{a_row}] "
            f"(+- {', '.join(f'{e:.2g}' for e in ml.stderr)}), Q = {ml.q:.4g} +- "
            f"{ml.q_stderr:.2g}, R = {ml.r:.4g} +- {ml.r_stderr:.2g} ({u})^2, H = [1, 0, ...]"
        )
    else:
        lines.append(
            f"  state space   the study's: A[0] = [{a_row}], Q = {m.Q[0, 0]:.4g}, "
            f"R = {m.R[0, 0]:.4g} ({u})^2, H = [1, 0, ...]"
        )
    lines.extend(f"  note: {n}" for n in c.notes)
    return "\n".join(lines)


def load(args: argparse.Namespace) -> Recording:
    """Read the log with the shared reader options; keep ``--channel``; require uniform samples."""
    rec = read_log(args)
    if args.channel:
        missing = [c for c in args.channel if c not in rec.names]
        if missing:
            raise InvalidParameterError(
                f"{args.file}: no channel {', '.join(missing)}; the log has {', '.join(rec.names)}"
            )
        rec = rec.select(args.channel)
    rec.require_uniform("time-series modelling")
    return rec


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def _report(out: Path, source: str, models: list[ChannelModel], rate: float, text: str) -> None:
    from imunoise.report import model_plots  # noqa: PLC0415 (matplotlib only when asked)

    parts = [f"# imunoise model: {source}", "", "```", text, "```", ""]
    for c in models:
        base = _safe(c.name)
        pg = preprocess.periodogram(c.plot["cleaned"], rate)
        model_plots.signal_and_trend(
            c.plot["raw"],
            rate,
            out / f"{base}_signal.png",
            trend=c.plot["trend"],
            cleaned=c.plot["cleaned"],
            unit=c.unit,
            title=c.name,
        )
        model_plots.periodogram(
            pg, out / f"{base}_periodogram.png", test=c.periodicity, unit=c.unit, title=c.name
        )
        model_plots.correlograms(
            c.plot["acf"], c.plot["pacf"], out / f"{base}_acf_pacf.png", title=c.name
        )
        parts += [
            f"## {c.name} [{c.unit}]",
            "",
            f"![signal and trend]({base}_signal.png)",
            f"![periodogram]({base}_periodogram.png)",
            f"![ACF and PACF]({base}_acf_pacf.png)",
            "",
        ]
    write_text(out / "report.md", "\n".join(parts))


def run(args: argparse.Namespace) -> int:
    """Model every channel; print the findings; write JSON and the report when asked."""
    _arma_max(args.arma_max)
    _ar_order_choice(args.ar_order)
    if not 0.0 < args.alpha < 1.0:
        raise InvalidParameterError(f"--alpha {args.alpha}: give a level in (0, 1)")
    if args.ml_order < 1:
        raise InvalidParameterError(f"--ml-order {args.ml_order}: the AR state needs order >= 1")
    if args.r is not None and not (math.isfinite(args.r) and args.r >= 0):
        raise InvalidParameterError(f"--r {args.r}: a variance must be >= 0")
    if args.first is not None and args.first < 1:
        raise InvalidParameterError(f"--first {args.first}: give a number of samples >= 1")
    rec = load(args)
    stop = len(rec) if args.first is None else min(args.first, len(rec))
    models = []
    for i, c in enumerate(rec.channels):
        try:
            models.append(
                model_channel(c.name, np.asarray(rec.values[:stop, i]), rec.rate, c.unit, args)
            )
        except ImunoiseError as e:
            raise type(e)(f"{args.file}: channel {c.name}: {e}") from None
    text = "\n\n".join(_describe(c, rec.rate) for c in models)
    print(text)
    # Everything is computed before anything is written: an error above
    # leaves no output behind.
    if args.out:
        _report(args.out, str(args.file), models, rec.rate, text)
        print(f"\nwrote {args.out / 'report.md'} and {3 * len(models)} plots")
    if args.json:
        write_json(
            args.json,
            {
                "source": str(args.file),
                "rate_hz": rec.rate,
                "channels": {c.name: c.to_dict() for c in models},
            },
        )
        print(f"\nwrote {args.json}")
    return 0
