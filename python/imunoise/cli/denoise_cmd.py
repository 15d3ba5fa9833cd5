r"""``imunoise denoise``: filter each gyro/accelerometer channel with its noise model.

For each gyro and accelerometer channel of the log (in SI: rad/s, m/s^2) it
removes the channel's mean (the models are of zero-mean noise), gets a
linear Gaussian state space, runs the chosen filter(s) on the channel, adds
the mean back, and writes the original columns and one filtered column per
filter (``gx_kf``, ``gx_akf``, ``gx_pf``), with time, to ``--out``: CSV
with a units row under the header (as ``imunoise simulate`` writes), .npy
(columns in the order printed) or Parquet (each field's unit in its
metadata), by the extension.

Models (``--model``):

* ``ar1`` (default): the joint maximum-likelihood fit of an AR(1) state
  plus white measurement noise (:func:`imunoise.timeseries.fit_ar_noise`,
  what ``imunoise model`` builds by default), on the first 50000 samples
  divided by their standard deviation (Q and R scaled back).
* ``auto``: the AR order where the partial autocorrelation cuts off (the
  study's rule, :func:`imunoise.timeseries.ar_order_pacf`; at least 1, at
  most 8), then the same ML fit of that order.
* a JSON file with ``A``, ``H``, ``Q``, ``R`` (and optionally ``x0``,
  ``P0``): one model for every channel, or the file ``imunoise model
  --json`` writes, whose ``channels.NAME.state_space`` is used per channel.
  ``H`` must have one row: one measurement per step.

Filters (``--filter``): ``kf`` the Kalman filter, ``akf`` the Sage-Husa
adaptive Kalman filter (R estimated online, forgetting factor 0.99), ``pf``
the bootstrap particle filter (``--particles``, systematic resampling when
the effective sample size falls below half, seeded by ``--seed``), ``all``
the three. The summary gives each filter's output standard deviation
against the input's, its DC gain and its log-likelihood. The Kalman
filter's DC gain is exact: the sum of the impulse response of its
steady-state form :math:`x_t = (I - KH) A x_{t-1} + K z_t`, i.e.
:math:`H (I - (I - KH) A)^{-1} K`; the adaptive and particle filters are
not linear, so theirs is measured: the mean output over the second half of
a 2000-sample step of height one input standard deviation, divided by the
step. A DC gain below 1 is why the mean is removed first: the model pulls
the state towards zero.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from imunoise import timeseries
from imunoise.cli.parser import summary
from imunoise.cli.paths import out_file
from imunoise.cli.reader_options import add_reader_options, read_log
from imunoise.errors import ImunoiseError, InvalidParameterError, ShapeError
from imunoise.filters import AdaptiveKalmanFilter, FilterResult, KalmanFilter, ParticleFilter
from imunoise.report.files import write_text
from imunoise.statespace import StateSpace

if TYPE_CHECKING:
    from collections.abc import Callable

    import numpy.typing as npt

__all__ = [
    "FILTERS",
    "FilterSummary",
    "add_parser",
    "dc_gain",
    "denoise_channel",
    "fit_model",
    "load_model_file",
    "run",
]

#: The filters ``--filter`` runs, by the suffix of their column.
FILTERS: tuple[str, ...] = ("kf", "akf", "pf")
_OUTPUTS = (".csv", ".npy", ".parquet")
_FIT_SAMPLES = 50_000
_MAX_ORDER = 8
_STEP = 2000


def add_parser(sub: Any) -> None:
    """Register ``denoise`` on the sub-command parser ``sub``."""
    p = sub.add_parser(
        "denoise",
        help=summary("denoise"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", help="the log (CSV, .npy/.npz, .mat, Parquet, ROS bag, .ulg, .rda)")
    add_reader_options(p)
    p.add_argument("--filter", default="kf", help="kf, akf, pf or all (default kf)")
    p.add_argument(
        "--particles", type=int, default=1000, help="particles of the particle filter (1000)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the particle filter (0)")
    p.add_argument(
        "--model",
        default="ar1",
        help="ar1 (ML AR(1) + noise, default), auto (AR order by PACF), or a JSON file",
    )
    p.add_argument(
        "--out", type=out_file, required=True, help="output file: .csv, .npy or .parquet"
    )
    p.set_defaults(run=run)


# --------------------------------------------------------------------------- models


def fit_model(y: npt.NDArray[np.float64], how: str) -> tuple[StateSpace, str]:
    """The state space of a zero-mean channel ``y`` (n,), and a line saying how it was got.

    ``how`` is ``"ar1"`` or ``"auto"`` (see the module documentation).
    """
    cap = y[:_FIT_SAMPLES]
    order = 1
    rule = "AR(1)"
    if how == "auto":
        found = timeseries.ar_order_pacf(cap, max_lag=min(40, cap.size // 2 - 1)).order
        order = min(max(found, 1), _MAX_ORDER)
        rule = f"AR({order}) (PACF cut-off at {found}"
        rule += ")" if order == found else f", kept within 1..{_MAX_ORDER})"
    # The fit runs on the series divided by its standard deviation and Q, R
    # are scaled back (the model is equivariant under scaling): statsmodels'
    # optimiser, fed variances of 1e-6 (rad/s)^2, stops far from the optimum.
    scale = float(np.std(cap)) or 1.0
    fit = timeseries.fit_ar_noise(cap / scale, order)
    note = "" if fit.converged else "; the fit did not converge"
    model = StateSpace.ar(list(fit.coefficients), q=fit.q * scale**2, r=fit.r * scale**2)
    return model, f"{rule} state + white noise, ML fit on {cap.size} samples{note}"


def _model_from(entry: Any, where: str) -> StateSpace:
    if not isinstance(entry, dict) or not {"A", "H", "Q", "R"} <= set(entry):
        raise ShapeError(
            f"{where}: a model needs the keys A, H, Q, R (and optionally x0, P0), "
            "as `imunoise model --json` writes under channels.NAME.state_space"
        )
    try:
        model = StateSpace(
            entry["A"], entry["H"], entry["Q"], entry["R"], entry.get("x0"), entry.get("P0")
        )
    except (TypeError, ValueError) as e:
        if isinstance(e, ImunoiseError):
            raise type(e)(f"{where}: {e}") from None
        raise ShapeError(f"{where}: the matrices cannot be read: {e}") from None
    if model.n_obs != 1:
        raise ShapeError(
            f"{where}: H has shape {model.H.shape}; denoise filters one measurement per "
            f"step, so H must be (1, {model.n_states})"
        )
    return model


def load_model_file(path: Path, names: tuple[str, ...]) -> dict[str, StateSpace]:
    """The model of each channel in ``names`` from the JSON file ``path``.

    The file holds one model (``{"A": ..., "H": ..., "Q": ..., "R": ...}``)
    used for every channel, or ``{"channels": {NAME: {"state_space":
    {...}}}}`` as ``imunoise model --json`` writes it.
    """
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InvalidParameterError(f"--model {path}: not a JSON file ({e})") from None
    if isinstance(doc, dict) and "channels" in doc and "A" not in doc:
        chans = doc["channels"]
        if not isinstance(chans, dict):
            raise ShapeError(f"--model {path}: 'channels' must map channel names to models")
        out = {}
        for n in names:
            if n not in chans:
                raise InvalidParameterError(
                    f"--model {path}: no model for channel {n}; the file has "
                    f"{', '.join(map(str, chans)) or 'none'}"
                )
            entry = chans[n]
            if isinstance(entry, dict) and "state_space" in entry:
                entry = entry["state_space"]
            out[n] = _model_from(entry, f"--model {path}: channel {n}")
        return out
    model = _model_from(doc, f"--model {path}")
    return dict.fromkeys(names, model)


# --------------------------------------------------------------------------- filters


def dc_gain(model: StateSpace, gain: npt.NDArray[np.float64]) -> float:
    r"""DC gain of the steady-state Kalman filter: the sum of its impulse response.

    The filter :math:`x_t = (I - KH) A x_{t-1} + K z_t`, output
    :math:`H x_t`, has the transfer function
    :math:`H (I - (I - KH) A q^{-1})^{-1} K`; at :math:`q = 1`:
    :math:`H (I - (I - KH) A)^{-1} K`.

    For the scalar AR(1) ``A = 0.5``, ``Q = R = 1``: the steady prior
    variance solves :math:`M^2 - 0.25 M - 1 = 0`, :math:`M = 1.13278`,
    :math:`K = M / (M + 1) = 0.53114`, and the gain is
    :math:`K / (1 - (1 - K) A) = 0.69377`:

    >>> m = StateSpace.ar([0.5], q=1.0, r=1.0)
    >>> round(dc_gain(m, KalmanFilter(m).gain), 5)
    0.69377
    """
    k = model.n_states
    f = (np.eye(k) - gain @ model.H) @ model.A
    return float((model.H @ np.linalg.solve(np.eye(k) - f, gain))[0, 0])


def _run_filter(
    name: str, model: StateSpace, z: npt.NDArray[np.float64], args: argparse.Namespace
) -> FilterResult:
    r: Any
    if name == "kf":
        r = KalmanFilter(model).filter(z)
    elif name == "akf":
        r = AdaptiveKalmanFilter(model).filter(z)
    else:
        r = ParticleFilter(model, particles=args.particles, seed=args.seed).filter(z)
    assert isinstance(r, FilterResult)
    return r


@dataclass(frozen=True)
class FilterSummary:
    """One filter's output on one channel (``to_dict`` for JSON)."""

    filter: str
    column: str
    std: float
    dc_gain: float
    dc_gain_method: str
    loglik: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "filter": self.filter,
            "column": self.column,
            "std": self.std,
            "dc_gain": self.dc_gain,
            "dc_gain_method": self.dc_gain_method,
            "loglik": self.loglik,
        }


def denoise_channel(
    name: str,
    x: npt.NDArray[np.float64],
    model: StateSpace,
    filters: tuple[str, ...],
    args: argparse.Namespace,
) -> tuple[dict[str, npt.NDArray[np.float64]], list[FilterSummary]]:
    """Filter one channel ``x`` (n,), SI; the filtered columns (mean added back) and summaries."""
    mean = float(np.mean(x))
    z = x - mean
    scale = float(np.std(z)) or 1.0
    columns = {}
    summaries = []
    for f in filters:
        r = _run_filter(f, model, z, args)
        out = r.x @ model.H[0] + mean
        columns[f"{name}_{f}"] = np.ascontiguousarray(out)
        kf_gain = KalmanFilter(model).gain if f == "kf" else None
        if kf_gain is not None:
            g, how = dc_gain(model, kf_gain), "sum of the steady-state impulse response"
        else:
            step = _run_filter(f, model, np.full(_STEP, scale), args)
            g = float(np.mean(step.x[_STEP // 2 :] @ model.H[0])) / scale
            how = f"measured: mean output / step on a {_STEP}-sample step"
        summaries.append(
            FilterSummary(
                filter=f,
                column=f"{name}_{f}",
                std=float(np.std(out)),
                dc_gain=g,
                dc_gain_method=how,
                loglik=float(r.loglik),
            )
        )
    return columns, summaries


# --------------------------------------------------------------------------- output


def _atomic(path: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it over ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        Path(tmp).replace(path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _write(path: Path, names: list[str], units: list[str], cols: list[Any]) -> None:
    import pyarrow as pa  # noqa: PLC0415 (only when writing)

    suffix = path.suffix.lower()
    if suffix == ".npy":
        data = np.column_stack(cols)
        _atomic(path, lambda p: np.save(p, data))
    elif suffix == ".parquet":
        import pyarrow.parquet as pq  # noqa: PLC0415

        fields = [
            pa.field(n, pa.float64(), metadata={"unit": u})
            for n, u in zip(names, units, strict=True)
        ]
        table = pa.Table.from_arrays([pa.array(c) for c in cols], schema=pa.schema(fields))
        _atomic(path, lambda p: pq.write_table(table, p))
    else:
        from pyarrow import csv  # noqa: PLC0415

        table = pa.Table.from_arrays([pa.array(c) for c in cols], names=names)
        buf = io.BytesIO()
        csv.write_csv(table, buf, csv.WriteOptions(include_header=False))
        head = ",".join(names) + "\n" + ",".join(units) + "\n"
        write_text(path, head + buf.getvalue().decode("ascii"))


# --------------------------------------------------------------------------- command


def _filters(text: str) -> tuple[str, ...]:
    if text == "all":
        return FILTERS
    if text not in FILTERS:
        raise InvalidParameterError(
            f"--filter {text!r}: unknown filter; choose one of {', '.join(FILTERS)} or all"
        )
    return (text,)


def _g(v: float) -> str:
    return f"{v:.4g}" if math.isfinite(v) else "-"


def _matrix(m: npt.NDArray[np.float64]) -> str:
    return "[" + "; ".join(", ".join(f"{v:.4g}" for v in row) for row in m) + "]"


def _describe_model(m: StateSpace, u: str) -> str:
    """``A, H, Q, R`` with units; an AR(p) companion form by its first row and ``Q[0, 0]``."""
    k = m.n_states
    companion = (
        k > 1
        and np.array_equal(m.A[1:], np.eye(k - 1, k))
        and np.array_equal(m.H, np.eye(1, k))
        and np.count_nonzero(m.Q) == (m.Q[0, 0] != 0)
    )
    r = f"R = {m.R[0, 0]:.4g} ({u})^2 (discrete, per sample)"
    if companion:
        return (
            f"A[0] = {_matrix(m.A[:1])} (AR({k}) companion form), H = [1, 0, ...], "
            f"Q[0, 0] = {m.Q[0, 0]:.4g} ({u})^2, {r}"
        )
    return f"A = {_matrix(m.A)}, H = {_matrix(m.H)}, Q = {_matrix(m.Q)} ({u})^2, {r}"


def _check(args: argparse.Namespace) -> tuple[tuple[str, ...], Path | None]:
    filters = _filters(args.filter)
    if args.particles < 1:
        raise InvalidParameterError(
            f"--particles {args.particles}: the particle filter needs at least 1 particle "
            "(hundreds to thousands for a useful estimate)"
        )
    if args.out.suffix.lower() not in _OUTPUTS:
        raise InvalidParameterError(
            f"--out {args.out}: unknown output format {args.out.suffix or '(no extension)'!r}; "
            "write .csv, .npy or .parquet"
        )
    if Path(args.file).resolve() == args.out.resolve():
        raise InvalidParameterError(
            f"--out {args.out} is the input log; write the filtered log to another file"
        )
    model_file = None
    if args.model not in ("ar1", "auto"):
        model_file = Path(args.model)
        if not model_file.is_file():
            raise InvalidParameterError(
                f"--model {args.model}: give ar1, auto or an existing JSON model file"
            )
    return filters, model_file


def run(args: argparse.Namespace) -> int:
    """Fit or load the models, filter, print the summary, write the file."""
    filters, model_file = _check(args)
    rec = read_log(args)
    rec.require_uniform("denoising")
    targets = [i for i, c in enumerate(rec.channels) if c.kind in ("gyro", "accel")]
    if not targets:
        raise InvalidParameterError(
            f"{args.file}: no gyro or accelerometer channel among {', '.join(rec.names)}; "
            "name them with --columns (e.g. 'time=0,gx=1') and give --gyro-units/--accel-units"
        )
    tnames = tuple(rec.channels[i].name for i in targets)
    given = None if model_file is None else load_model_file(model_file, tnames)
    names = ["t", *rec.names]
    units = ["s", *(c.unit for c in rec.channels)]
    cols: list[Any] = [rec.time, *(rec.values[:, i] for i in range(len(rec.channels)))]
    lines = []
    for i in targets:
        c = rec.channels[i]
        x = np.asarray(rec.values[:, i], dtype=np.float64)
        try:
            if given is None:
                model, how = fit_model(x - np.mean(x), args.model)
            else:
                model, how = given[c.name], f"from {model_file}"
            filtered, summaries = denoise_channel(c.name, x, model, filters, args)
        except ImunoiseError as e:
            raise type(e)(f"{args.file}: channel {c.name}: {e}") from None
        for col, values in filtered.items():
            names.append(col)
            units.append(c.unit)
            cols.append(values)
        u = c.unit
        sd = float(np.std(x))
        lines += [
            (
                f"{c.name} [{u}], {len(rec)} samples at {rec.rate:g} Hz; mean "
                f"{np.mean(x):.6g} {u} removed before filtering and added back"
            ),
            f"  model  {how}: {_describe_model(model, u)}",
        ]
        if "pf" in filters and model.R[0, 0] < 1e-6 * float(np.var(x)):
            lines.append(
                f"  note   R is {model.R[0, 0]:.3g} ({u})^2, nearly 0 against the channel's "
                f"variance {np.var(x):.3g} ({u})^2: the particle weights collapse onto one "
                "particle, so its output and log-likelihood are unreliable; the Kalman filter "
                "is exact for this model"
            )
        lines += [
            f"  {s.filter:<4}   std {_g(s.std)} {u} against the input's {_g(sd)} {u} "
            f"(ratio {_g(s.std / sd if sd else math.nan)}); DC gain {s.dc_gain:.4g} "
            f"({s.dc_gain_method}); log-likelihood {s.loglik:.6g} nats"
            for s in summaries
        ]
    # Everything is computed before anything is written: an error above
    # leaves no output behind.
    _write(args.out, names, units, cols)
    print("\n".join(lines))
    print(f"\nwrote {args.out}: columns {', '.join(names)}", file=sys.stderr)
    return 0
