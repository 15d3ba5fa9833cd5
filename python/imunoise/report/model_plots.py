"""Plots of the modelling steps: signal and trend, periodogram, ACF and PACF.

matplotlib with the non-interactive Agg backend; every figure is written
atomically (a temporary file in the target folder, then renamed), so a
report folder never holds half a PNG.

>>> import numpy as np, tempfile
>>> from imunoise import timeseries
>>> from imunoise.report import model_plots
>>> x = np.random.default_rng(0).standard_normal(2_000)
>>> with tempfile.TemporaryDirectory() as d:
...     p = model_plots.correlograms(
...         timeseries.acf(x, nlags=20), timeseries.pacf(x, nlags=20), f"{d}/c.png", title="x"
...     )
...     p.stat().st_size > 1000
True
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib as mpl

mpl.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from imunoise.preprocess import Periodicity, Periodogram
    from imunoise.timeseries import Correlogram

__all__ = ["correlograms", "periodogram", "signal_and_trend"]


def _save(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Render ``fig`` as PNG and write it atomically to ``path``."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(buf.getvalue())
            f.flush()
            os.fsync(f.fileno())
        Path(tmp).replace(target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def _envelope(
    t: npt.NDArray[np.float64], y: npt.NDArray[np.float64], bins: int = 2000
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Min/max of ``y`` in ``bins`` equal slices (a long log drawn faithfully and fast)."""
    if y.size <= 2 * bins:
        return t, y, y
    edges = np.linspace(0, y.size, bins + 1).astype(int)
    lo = np.minimum.reduceat(y, edges[:-1])
    hi = np.maximum.reduceat(y, edges[:-1])
    return t[edges[:-1]], lo, hi


def signal_and_trend(
    raw: npt.ArrayLike,
    rate: float,
    path: str | os.PathLike[str],
    *,
    trend: npt.ArrayLike | None = None,
    cleaned: npt.ArrayLike | None = None,
    unit: str = "",
    title: str = "",
) -> Path:
    """The raw signal (min/max envelope), its fitted trend, and the cleaned signal.

    ``raw``, ``trend`` and ``cleaned`` are ``(n,)`` in ``unit``; ``rate`` in Hz.
    """
    y = np.asarray(raw, dtype=np.float64)
    t = np.arange(y.size) / rate
    rows = 2 if cleaned is not None else 1
    fig, axes = plt.subplots(rows, 1, figsize=(9, 3.2 * rows), squeeze=False, sharex=True)
    ax: Axes = axes[0, 0]
    tt, lo, hi = _envelope(t, y)
    ax.fill_between(tt, lo, hi, color="0.6", lw=0, label="raw (min/max)")
    if trend is not None:
        tr = np.asarray(trend, dtype=np.float64)
        ax.plot(np.arange(tr.size) / rate, tr, color="C3", lw=1.5, label="trend + bias")
    ax.set_ylabel(f"[{unit}]" if unit else "")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    if cleaned is not None:
        c = np.asarray(cleaned, dtype=np.float64)
        tc, clo, chi = _envelope(np.arange(c.size) / rate, c)
        axes[1, 0].fill_between(tc, clo, chi, color="C0", lw=0, label="cleaned (min/max)")
        axes[1, 0].set_ylabel(f"[{unit}]" if unit else "")
        axes[1, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    return _save(fig, path)


def periodogram(
    pg: Periodogram,
    path: str | os.PathLike[str],
    *,
    test: Periodicity | None = None,
    unit: str = "",
    title: str = "",
) -> Path:
    """Periodogram (log-log) with the lines Fisher's g test found significant marked."""
    fig, ax = plt.subplots(figsize=(9, 3.6))
    f = pg.freq[1:]
    p = np.maximum(pg.power[1:], np.finfo(np.float64).tiny)
    if f.size > 20000:  # thin for drawing: keep every bin's maximum in slices
        edges = np.unique(np.geomspace(1, f.size, 20000).astype(int)) - 1
        p = np.maximum.reduceat(p, edges)
        f = f[edges]
    ax.loglog(f, p, color="C0", lw=0.6, zorder=3)
    if test is not None:
        for line in test.significant:
            ax.axvline(line.frequency_hz, color="C3", ls=":", lw=0.8, alpha=0.6, zorder=1)
            ax.annotate(
                f" {line.period_s:.4g} s (p "
                + (f"= {line.pvalue:.1e})" if line.pvalue > 0 else "< 1e-16)"),
                (line.frequency_hz * 1.05, float(p.max())),
                fontsize=7,
                color="C3",
                rotation=90,
                va="top",
            )
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"PSD [({unit})^2/Hz]" if unit else "PSD")
    ax.set_title(title)
    fig.tight_layout()
    return _save(fig, path)


def correlograms(
    acf: Correlogram, pacf: Correlogram, path: str | os.PathLike[str], *, title: str = ""
) -> Path:
    """ACF and PACF stems with the white-noise band (and Bartlett's ACF interval)."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
    for ax, c in zip(axes, (acf, pacf), strict=True):
        lags = c.lags[1:]
        ax.vlines(lags, 0, c.values[1:], color="C0")
        ax.plot(lags, c.values[1:], "o", color="C0", ms=3)
        ax.axhline(0, color="k", lw=0.5)
        ax.fill_between(
            lags, -c.band, c.band, color="C1", alpha=0.25, lw=0, label=f"{1 - c.alpha:.0%} band"
        )
        if c.kind == "acf":
            ax.plot(lags, c.high[1:] - c.values[1:], color="C2", lw=0.7, label="Bartlett")
            ax.plot(lags, c.low[1:] - c.values[1:], color="C2", lw=0.7)
        ax.set_xlabel("lag [samples]")
        ax.set_title(f"{c.kind.upper()} {title}".strip())
        ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)
