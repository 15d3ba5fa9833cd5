"""The terminal table and the Markdown/HTML report of an :class:`Analysis`."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from imunoise.analysis import Analysis
from imunoise.report.files import write_text

__all__ = ["markdown", "print_tables", "table", "write_report"]


def _fmt(v: float | None, ci: tuple[float, float] | None) -> str:
    if v is None:
        return "-"
    if ci is None:
        return f"{v:.4g}"
    return f"{v:.4g} [{ci[0]:.3g}, {ci[1]:.3g}]"


def table(analysis: Analysis) -> str:
    """Per-channel terms in engineering units, continuous and discrete forms."""
    out = []
    for c in analysis.channels.values():
        m = c.model
        out.append(
            f"{c.name} ({c.sensor}, mean {c.mean:.6g} {c.unit}), method {m.method}, "
            f"{m.ci:g} intervals"
        )
        for sym, t in m.terms.items():
            val = _fmt(t.value, t.ci)
            where = f"at {t.tau_s:.3g} s" if t.tau_s else ""
            tail = t.reason if t.value is None and t.reason else where
            out.append(f"  {sym}  {t.name:<25} {val:>36} {t.unit:<14} {tail}")
        for key, fig in {**m.continuous, **m.discrete}.items():
            out.append(f"  {key:<28} {_fmt(fig.value, fig.ci):>36} {fig.unit:<16} {fig.form}")
    out.extend(f"note: {n}" for n in analysis.notes)
    return "\n".join(out)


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
        for sym, term in m.terms.items():
            ci = "" if term.ci is None else f"{term.ci[0]:.4g} - {term.ci[1]:.4g}"
            val = "-" if term.value is None else f"{term.value:.4g}"
            why = (
                (term.reason or "")
                if term.value is None
                else (f"{term.tau_s:.3g} s" if term.tau_s else "")
            )
            t.add_row(f"{sym} {term.name}", val, ci, term.unit, why)
        for key, fig in {**m.continuous, **m.discrete}.items():
            ci = "" if fig.ci is None else f"{fig.ci[0]:.4g} - {fig.ci[1]:.4g}"
            val = "-" if fig.value is None else f"{fig.value:.4g}"
            t.add_row(key, val, ci, fig.unit, fig.form)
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
        for sym, t in c.model.terms.items():
            ci = "" if t.ci is None else f"{t.ci[0]:.4g} - {t.ci[1]:.4g}"
            val = "-" if t.value is None else f"{t.value:.4g}"
            why = (t.reason or "") if t.value is None else (f"{t.tau_s:.3g} s" if t.tau_s else "")
            lines.append(f"| {c.name} | {sym} ({t.name}) | {val} | {ci} | {t.unit} | {why} |")
        for key, f in {**c.model.continuous, **c.model.discrete}.items():
            val = "-" if f.value is None else f"{f.value:.4g}"
            lines.append(f"| {c.name} | {key} | {val} | | {f.unit} | {f.form} |")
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
