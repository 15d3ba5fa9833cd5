"""Fleet plots of a batch: each noise term's spread across units (matplotlib, Agg).

One PNG per sensor kind and term, ``spread_<sensor>_<term>.png``: one
column per channel (gx, gy, ...), a box of the values across the logs, and
each log's value as a dot with its interval as a bar (jittered sideways so
many logs stay apart). Values are in the units of the logs' ``analysis.json``
(deg/sqrt(h), deg/h, ... for gyros; m/s/sqrt(h), mg, ... for accelerometers).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib as mpl

mpl.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

__all__ = ["plot_spread", "spread"]

_SENSORS = {"gyro": "Gyroscope", "accel": "Accelerometer"}


def spread(
    rows: Sequence[dict[str, Any]], sensor: str, term: str
) -> dict[tuple[str, str], list[tuple[float, float, float]]]:
    """{(channel, unit): [(value, low, high), ...]} of ``term`` over the ok rows.

    Logs where the term was not resolved are left out; a term without an
    interval has low = high = value.
    """
    out: dict[tuple[str, str], list[tuple[float, float, float]]] = {}
    for r in rows:
        if r.get("status") != "ok":
            continue
        for name, c in r["channels"].items():
            t = c["terms"].get(term)
            if c["sensor"] != sensor or t is None or t["value"] is None:
                continue
            lo, hi = t["ci"] if t["ci"] is not None else (t["value"], t["value"])
            out.setdefault((name, t["unit"]), []).append((t["value"], lo, hi))
    return out


def plot_spread(rows: Sequence[dict[str, Any]], out: Path, terms: Sequence[str]) -> list[Path]:
    """Write the spread plot of each term of ``terms`` for each sensor kind present; the paths.

    A (sensor, term) pair resolved in no log gets no plot.
    """
    written: list[Path] = []
    rng = np.random.default_rng(0)  # the sideways jitter only
    for sensor, title in _SENSORS.items():
        for term in terms:
            data = spread(rows, sensor, term)
            if not data:
                continue
            names = {
                c["terms"][term].get("name", term)
                for r in rows
                if r.get("status") == "ok"
                for c in r["channels"].values()
                if c["sensor"] == sensor and term in c["terms"]
            }
            fig, ax = plt.subplots(figsize=(max(5.0, 1.1 * len(data) + 2.5), 4.5), dpi=110)
            keys = list(data)
            ax.boxplot(
                [[v for v, _, _ in data[k]] for k in keys],
                positions=range(len(keys)),
                widths=0.5,
                showfliers=False,
            )
            for i, k in enumerate(keys):
                v = np.array(data[k])
                x = i + rng.uniform(-0.18, 0.18, len(v))
                err = np.abs(np.vstack([v[:, 0] - v[:, 1], v[:, 2] - v[:, 0]]))
                ax.errorbar(x, v[:, 0], yerr=err, fmt="o", ms=3, lw=0.8, alpha=0.7, color=f"C{i}")
            units = sorted({u for _, u in keys})
            ax.set_xticks(range(len(keys)))
            ax.set_xticklabels(
                [
                    f"{n}\n({len(data[(n, u)])} logs)" if len(units) == 1 else f"{n} [{u}]"
                    for n, u in keys
                ]
            )
            label = next(iter(names)) if len(names) == 1 else term
            ax.set_ylabel(f"{term} [{units[0]}]" if len(units) == 1 else term)
            ax.set_title(f"{title}: {term} ({label}) across units, with intervals")
            ax.grid(visible=True, axis="y", alpha=0.3)
            fig.tight_layout()
            path = out / f"spread_{sensor}_{term}.png"
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f".{path.name}.tmp.png")
            fig.savefig(tmp)
            plt.close(fig)
            tmp.replace(path)
            written.append(path)
    return written
