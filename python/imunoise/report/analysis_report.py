"""The terminal table and the Markdown/HTML report of an :class:`Analysis`."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from imunoise.analysis import Analysis, ChannelAnalysis
from imunoise.report.files import write_text

__all__ = ["markdown", "print_tables", "write_report"]


def _rows(c: ChannelAnalysis) -> list[tuple[str, str, str, str, str]]:
    """(term, value, interval, unit, read at / why not) of one channel's table.

    The terms in engineering units, then the continuous and discrete forms;
    the same rows serve the terminal and the Markdown report.
    """

    def cells(v: float | None, ci: tuple[float, float] | None) -> tuple[str, str]:
        val = "-" if v is None else f"{v:.4g}"
        return val, "" if ci is None else f"{ci[0]:.4g} - {ci[1]:.4g}"

    rows = []
    for sym, t in c.model.terms.items():
        read_at = f"{t.tau_s:.3g} s" if t.tau_s else ""
        why = (t.reason or "") if t.value is None else read_at
        rows.append((f"{sym} {t.name}", *cells(t.value, t.ci), t.unit, why))
    for key, f in {**c.model.continuous, **c.model.discrete}.items():
        rows.append((key, *cells(f.value, f.ci), f.unit, f.form))
    return rows


def print_tables(analysis: Analysis, file: Any = None) -> None:
    """One rich table per channel on the terminal (plain text when piped)."""
    from rich.console import Console  # noqa: PLC0415 (the CLI's dependency only)
    from rich.table import Table  # noqa: PLC0415

    console = Console(file=file, width=140, highlight=False)
    for c in analysis.channels.values():
        m = c.model
        t = Table(
            title=f"{c.name}: {c.sensor}, mean {c.mean:.6g} {c.unit}, method {m.method}, "
            f"{m.ci:g} intervals",
            title_justify="left",
        )
        for col in ("term", "value", "interval", "unit", "read at / why not"):
            t.add_column(col)
        for row in _rows(c):
            t.add_row(*row)
        console.print(t)
    for n in analysis.notes:
        console.print(f"note: {n}")


def markdown(analysis: Analysis, images: dict[str, str], settings: dict[str, Any]) -> str:
    """The report in Markdown (images referenced by relative path)."""
    lines = ["# imunoise analysis", ""]
    src = analysis.input.get("path", "")
    lines += [f"Input: `{src}` at {analysis.rate:g} Hz.", ""]
    for sensor, img in images.items():
        lines += [f"## {sensor}", "", f"![{sensor} Allan deviation]({img})", ""]
    lines += [
        "## Noise terms",
        "",
        "| channel | term | value | interval | unit | read at / why not |",
        "|---|---|---|---|---|---|",
    ]
    for c in analysis.channels.values():
        lines += [f"| {c.name} | {' | '.join(row)} |" for row in _rows(c)]
    timing = analysis.input.get("timing")
    if timing:
        lines += ["", "## Timing of the input", ""]
        lines += [f"- {k}: {v}" for k, v in timing.items()]
    lines += ["", "## Settings", ""] + [f"- {k}: {v}" for k, v in settings.items()]
    if analysis.notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in analysis.notes]
    return "\n".join(lines) + "\n"


def write_report(analysis: Analysis, out: Path, settings: dict[str, Any]) -> list[Path]:
    """Write ``report.md``, ``report.html`` and the plots into ``out``."""
    # Imported here: matplotlib loads only when a report is asked for.
    from imunoise.report.allan_plots import plot_sensor  # noqa: PLC0415

    written: list[Path] = []
    images = {}
    for sensor, title in (("gyro", "Gyroscope"), ("accel", "Accelerometer")):
        p = plot_sensor(analysis, sensor, out / f"allan_{sensor}.png")
        if p is not None:
            images[title] = p.name
            written.append(p)
    md = markdown(analysis, images, settings)
    written.append(write_text(out / "report.md", md))
    body = "\n".join(
        f'<img src="{html.escape(i)}" alt="{html.escape(t)}">' for t, i in images.items()
    )
    page = (
        "<!doctype html><meta charset=utf-8><title>imunoise analysis</title>"
        f"<body>{body}<pre>{html.escape(md)}</pre></body>\n"
    )
    written.append(write_text(out / "report.html", page))
    return written
