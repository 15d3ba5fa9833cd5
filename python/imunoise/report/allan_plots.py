"""Allan deviation plots: log-log, interval band, fitted model, each term's line.

The only matplotlib user for the Allan analysis (Agg backend: no display
needed). One figure per sensor (gyro, accelerometer) with every axis.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib as mpl

mpl.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from imunoise.analysis import Analysis
from imunoise.noise import FLOOR

__all__ = ["plot_sensor"]

# Each term's Allan deviation as a function of tau (SI value v).
_LINES = {
    "Q": lambda v, t: math.sqrt(3.0) * v / t,
    "N": lambda v, t: v / np.sqrt(t),
    "B": lambda v, t: FLOOR * v * np.ones_like(t),
    "K": lambda v, t: v * np.sqrt(t / 3.0),
    "R": lambda v, t: v * t / math.sqrt(2.0),
}
_READ_AT = {"Q": math.sqrt(3.0), "N": 1.0, "K": 3.0, "R": math.sqrt(2.0)}


def plot_sensor(analysis: Analysis, sensor: str, path: Path) -> Path | None:
    """Write the Allan deviation plot of every ``sensor`` channel to ``path`` (PNG).

    Returns the path, or None when the analysis has no such channel.
    """
    chans = [c for c in analysis.channels.values() if c.sensor == sensor]
    if not chans:
        return None
    unit = "rad/s" if sensor == "gyro" else "m/s^2"
    fig, ax = plt.subplots(figsize=(8, 5.5), dpi=110)
    for i, c in enumerate(chans):
        color = f"C{i}"
        r = c.allan
        ax.fill_between(r.tau, r.ci_low, r.ci_high, color=color, alpha=0.2, lw=0)
        ax.loglog(r.tau, r.adev, "o-", ms=2.5, lw=1, color=color, label=f"{c.name} ADEV")
        ax.loglog(r.tau, np.sqrt(c.model.model_avar), "--", lw=1, color=color, alpha=0.8)
        for sym, term in c.model.terms.items():
            if term.value_si is None:
                continue
            line = _LINES[sym](term.value_si, r.tau)
            ax.loglog(r.tau, line, ":", lw=0.8, color=color, alpha=0.7)
            at = _READ_AT.get(sym, term.tau_s or 1.0)
            y = _LINES[sym](term.value_si, np.array([at]))[0]
            ax.plot([at], [y], "s", ms=4, color=color)
            if i == 0:
                ax.annotate(sym, (at, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_xlabel("tau [s]")
    ax.set_ylabel(f"Allan deviation [{unit}]")
    ax.set_title(
        f"{'Gyroscope' if sensor == 'gyro' else 'Accelerometer'}: overlapping ADEV, "
        f"{chans[0].allan.ci or 0.683:g} interval (band), fit (dashed), terms (dotted)"
    )
    ax.grid(visible=True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    tmp.replace(path)
    return path
