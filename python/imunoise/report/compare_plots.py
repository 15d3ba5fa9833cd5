"""Plots of ``imunoise compare`` and ``imunoise paper``: the study's Figs. 5-9 redrawn.

matplotlib with the Agg backend; every PNG is written atomically (see
:mod:`imunoise.report.model_plots`).

>>> import numpy as np, tempfile
>>> from imunoise.report import compare_plots
>>> t = np.arange(100.0)
>>> with tempfile.TemporaryDirectory() as d:
...     p = compare_plots.traces(t, {"raw": np.sin(t), "kf": 0.5 * np.sin(t)}, f"{d}/t.png",
...                              unit="rad/s", title="x")
...     p.stat().st_size > 1000
True
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import matplotlib as mpl

mpl.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from imunoise.allan import AllanResult
from imunoise.report.model_plots import _save  # the shared atomic PNG writer

__all__ = ["allan_curves", "bode", "sweep", "traces"]

Array = npt.NDArray[np.float64]


def allan_curves(
    curves: Mapping[str, AllanResult],
    path: str | os.PathLike[str],
    *,
    unit: str,
    scale: float = 1.0,
    title: str = "",
) -> Path:
    """Allan deviation of every row on one log-log plot (the study's Fig. 9).

    ``scale`` converts the SI deviation to the plotted ``unit`` (deg/h: 180/pi*3600).
    """
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, r in curves.items():
        ax.loglog(r.tau, np.asarray(r.adev) * scale, label=name)
    ax.set_xlabel("averaging time tau [s]")
    ax.set_ylabel(f"Allan deviation [{unit}]")
    ax.grid(visible=True, which="both", alpha=0.3)
    ax.legend()
    ax.set_title(title)
    return _save(fig, path)


def traces(
    t: Array,
    series: Mapping[str, Array],
    path: str | os.PathLike[str],
    *,
    unit: str,
    title: str = "",
    ylabel: str = "",
) -> Path:
    """Several traces against time (the study's Figs. 5-8)."""
    fig, ax = plt.subplots(figsize=(8, 4))
    for name, y in series.items():
        ax.plot(t, y, label=name, lw=0.8)
    ax.set_xlabel("time [s]" if not ylabel else "step n")
    ax.set_ylabel(ylabel or f"rate [{unit}]")
    ax.grid(visible=True, alpha=0.3)
    ax.legend()
    ax.set_title(title)
    return _save(fig, path)


def sweep(
    particles: Array,
    mean: Array,
    low: Array,
    high: Array,
    path: str | os.PathLike[str],
    *,
    reference: float | None = None,
    ylabel: str,
    title: str = "",
) -> Path:
    """A quantity against particle count, with its interval and a reference line."""
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogx(particles, mean, "o-", label="particle filter")
    ax.fill_between(particles, low, high, alpha=0.3)
    if reference is not None:
        ax.axhline(reference, color="k", ls="--", label="Kalman filter")
    ax.set_xlabel("particles")
    ax.set_ylabel(ylabel)
    ax.grid(visible=True, which="both", alpha=0.3)
    ax.legend()
    ax.set_title(title)
    return _save(fig, path)


def bode(
    freqs: Array,
    measured: Mapping[str, tuple[Array, Array]],
    analytic: Mapping[str, tuple[Array, Array]],
    path: str | os.PathLike[str],
    *,
    title: str = "",
) -> Path:
    """Gain and phase (deg) against frequency (Hz): measured as markers, analytic as lines.

    ``measured`` and ``analytic`` map a row name to ``(gain, phase_deg)``,
    each ``(len(freqs),)``.
    """
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for i, (name, (g, ph)) in enumerate(measured.items()):
        color = f"C{i}"
        ax1.semilogx(freqs, g, "o", color=color, label=name)
        ax2.semilogx(freqs, ph, "o", color=color)
        if name in analytic:
            ga, pa = analytic[name]
            ax1.semilogx(freqs, ga, "-", color=color, lw=0.8)
            ax2.semilogx(freqs, pa, "-", color=color, lw=0.8)
    ax1.set_ylabel("gain (output / true rate)")
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [Hz]")
    for ax in (ax1, ax2):
        ax.grid(visible=True, which="both", alpha=0.3)
    ax1.legend(fontsize="small", ncol=2)
    ax1.set_title(title)
    return _save(fig, path)
