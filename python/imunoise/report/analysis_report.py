"""The terminal table and the Markdown/HTML report of an :class:`Analysis`."""

from __future__ import annotations

import html
import sys
from pathlib import Path
from typing import Any

from imunoise.analysis import Analysis, ChannelAnalysis
from imunoise.report.files import write_text

__all__ = ["markdown", "plain_tables", "print_tables", "write_report"]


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


_HEAD = ("term", "value", "interval", "unit", "read at / why not")


def _title(c: ChannelAnalysis) -> str:
    m = c.model
    return (
        f"{c.name}: {c.sensor}, mean {c.mean:.6g} {c.unit}, method {m.method}, {m.ci:g} intervals"
    )


def plain_tables(analysis: Analysis) -> str:
    """The tables of :func:`print_tables` as aligned plain text, a line a row."""
    blocks = []
    for c in analysis.channels.values():
        rows = [_HEAD, *_rows(c)]
        widths = [max(len(r[i]) for r in rows) for i in range(len(_HEAD) - 1)]
        lines = [_title(c)]
        lines += [
            "  ".join(v.ljust(w) for v, w in zip(r, widths, strict=False)) + "  " + r[-1]
            for r in rows
        ]
        blocks.append("\n".join(lines))
    blocks += [f"note: {n}" for n in analysis.notes]
    return "\n\n".join(blocks) + "\n"


def print_tables(analysis: Analysis, file: Any = None) -> None:
    """One table per channel: rich's on a terminal, aligned plain text when piped.

    Piped output (a log, ``grep``, a script) gets :func:`plain_tables`: one
    line a row, and no start-up of rich (about 80 ms on six channels).
    """
    out = sys.stdout if file is None else file
    if not (hasattr(out, "isatty") and out.isatty()):
        out.write(plain_tables(analysis))
        return
    from rich.console import Console  # noqa: PLC0415 (the CLI's dependency only)
    from rich.table import Table  # noqa: PLC0415

    console = Console(file=out, width=140, highlight=False)
    for c in analysis.channels.values():
        t = Table(title=_title(c), title_justify="left")
        for col in _HEAD:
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
