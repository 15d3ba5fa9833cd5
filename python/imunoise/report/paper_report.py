r"""The report of ``imunoise paper``: conclusions computed from ``paper.json``, Markdown and HTML.

Everything here reads the ``paper.json`` document (a plain dict) and
nothing else, so every number in the report is one of its numbers:

* :func:`conclusions` derives the sentences from the numbers (whether PF
  and KF differ beyond the Monte Carlo spread, whether a filter's drop in
  N is explained by its DC gain, which filter keeps a moving rate, ...).
  The few figures it derives (a percentage, a slope) are returned with
  them and go into the document as ``"derived"``, so they too are in
  ``paper.json``.
* :func:`blocks` lays the report out as headings, paragraphs, lists,
  tables and figures; :func:`markdown` and :func:`html` render the same
  blocks. The HTML is self-contained: each figure is embedded as a
  base64 PNG (the PNG files also sit beside it in the report folder,
  which the Markdown links to).

Numbers are printed with 4 significant digits (:func:`fmt`).

>>> fmt(0.123456), fmt(None), fmt(12345.6)
('0.1235', '-', '1.235e+04')
"""

from __future__ import annotations

import base64
import html as _html
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["Block", "blocks", "conclusions", "fmt", "html", "markdown"]

#: Texts the report uses that hold digits; they go into paper.json as strings.
TEXTS: dict[str, str] = {
    "exp1": "Experiment 1: artificial AR(1) (the study's Figs. 5-7)",
    "exp2": "Experiment 2: static gyro (the study's Table I, Figs. 8-9)",
    "exp3": "Experiment 3: dynamic fidelity (beyond the study)",
    "study": "Hu (2019)",
    "interval": "95 % interval: mean +- 1.96 s / sqrt(runs)",
    "slope_reference": "N^-1/2 is a log-log slope of -0.5",
    "var_unit": "(rad/s)^2 per sample",
    "spread": "Monte Carlo 95 % spread",
    "root_n": "N^-1/2 (within 0.1 of the slope -0.5)",
    "rise": "rise: from 10 % to 90 % of the final value",
    "units_dyn": "gains: output/truth; phase: deg (negative lags); times: s; RMSE: deg/s",
    "ramp_units": "ramp slope in deg/s^2",
}


def fmt(v: Any) -> str:
    """A number with 4 significant digits; ``-`` for None."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    return f"{float(v):.4g}"


def _inside(v: float, ci: Sequence[float] | None) -> bool:
    return ci is not None and ci[0] <= v <= ci[1]


def _artificial(a: dict[str, Any], derived: dict[str, float]) -> list[str]:
    lo, hi = a["pf_minus_kf_rmse_ci"]
    if lo <= 0.0 <= hi:
        verdict = "the paired difference is not resolved either: they do not differ"
    elif a["pf_minus_kf_rmse"] > 0:
        verdict = "the paired difference is resolved: the PF is worse than the KF"
    else:
        verdict = "the paired difference is resolved: the PF is better than the KF"
    k_lo, k_hi = a["kf_rmse_ci"]
    half = (k_hi - k_lo) / 2.0
    derived["artificial_kf_rmse_ci_half_width"] = half
    spread = (
        f"inside the {TEXTS['spread']} of the KF's RMSE (half-width "
        if abs(a["pf_rmse"] - a["kf_rmse"]) <= half
        else f"outside the {TEXTS['spread']} of the KF's RMSE (half-width "
    )
    out = [
        (
            f"Over {a['runs']} runs the Kalman filter's RMSE against the truth is "
            f"{fmt(a['kf_rmse'])} [{fmt(k_lo)}, {fmt(k_hi)}] and the particle filter's "
            f"({a['particles']} particles) {fmt(a['pf_rmse'])} [{fmt(a['pf_rmse_ci'][0])}, "
            f"{fmt(a['pf_rmse_ci'][1])}] (measurement noise std {fmt(a['measurement_std'])}). "
            f"They differ by {fmt(a['pf_minus_kf_rmse'])}, {spread}{fmt(half)}); run by run "
            f"(same truth and noise) PF - KF = {fmt(a['pf_minus_kf_rmse'])} "
            f"[{fmt(lo)}, {fmt(hi)}]: "
            f"{verdict}."
        )
    ]
    sw = a.get("sweep") or []
    if len(sw) >= 2:
        s0, s1 = sw[0], sw[-1]
        slope = math.log(s1["distance_to_kf"] / s0["distance_to_kf"]) / math.log(
            s1["particles"] / s0["particles"]
        )
        derived["artificial_distance_slope"] = slope
        shape = f"as {TEXTS['root_n']}" if abs(slope + 0.5) <= 0.1 else f"not as {TEXTS['root_n']}"
        out.append(
            f"The PF's rms distance from the Kalman mean falls from {fmt(s0['distance_to_kf'])} "
            f"({s0['particles']} particles) to {fmt(s1['distance_to_kf'])} ({s1['particles']}), "
            f"log-log slope {fmt(slope)}: it converges to the Kalman filter {shape}."
        )
    return out


def _static(name: str, c: dict[str, Any], derived: dict[str, float]) -> list[str]:
    out = []
    raw = c["table"]["raw"]
    nu = c["units"]["N"]
    for k in ("kf", "akf", "pf"):
        if k not in c["table"] or raw["N"] is None or c["table"][k]["N"] is None:
            continue
        n, nn = c["table"][k]["N"], c["normalised"][k]["N"]
        g = c["dc_gain"][k]
        drop = 100.0 * (1.0 - n / raw["N"])
        derived[f"static_{name}_{k}_N_drop_pct"] = drop
        if nn is None:
            out.append(
                f"{name}, {k}: N falls from {fmt(raw['N'])} to {fmt(n)} {nu} "
                f"({fmt(drop)} %); its DC gain is {fmt(g)} and the normalised N is not resolved."
            )
            continue
        change = 100.0 * (nn / raw["N"] - 1.0)
        derived[f"static_{name}_{k}_N_norm_change_pct"] = change
        ci = raw["N_ci"]
        if _inside(nn, ci):
            why = (
                "inside the raw N's interval {iv}: the drop is explained by the DC gain, "
                "the output is the log scaled down"
            )
        else:
            removed = -change
            derived[f"static_{name}_{k}_N_removed_pct"] = removed
            why = (
                "outside the raw N's interval {iv}: the DC gain does not explain the whole drop "
                f"(beyond the scaling, N is {fmt(removed)} % "
                + ("lower" if removed > 0 else "higher")
                + ")"
            )
        out.append(
            f"{name}, {k}: N falls from {fmt(raw['N'])} to {fmt(n)} {nu} ({fmt(drop)} %); its "
            f"DC gain is {fmt(g)}, and divided by it N is {fmt(nn)} {nu} ({fmt(change)} % from "
            f"raw), " + why.format(iv=f"[{fmt(ci[0])}, {fmt(ci[1])}] (level {fmt(c['ci'])})") + "."
        )
    return out


def _dynamic(d: dict[str, Any]) -> list[str]:
    rows = d["rows"]
    band = d["settling_band"]
    out = []
    keep = [k for k, r in rows.items() if k != "raw" and abs(r["step_gain"] - 1.0) <= band]
    lose = [k for k, r in rows.items() if k != "raw" and abs(r["step_gain"] - 1.0) > band]
    if keep:
        out.append(
            "Keep a constant rate (step gain off unity by no more than the settling band, "
            f"{fmt(band)}): {', '.join(keep)}."
        )
    if lose:
        parts = [f"{k} {fmt(rows[k]['step_gain'])}" for k in lose]
        out.append(f"Scale a constant rate down (measured step gain): {', '.join(parts)}.")
    if "kf" in rows:
        r = rows["kf"]
        out.append(
            f"The study's noise-state KF passes a step at {fmt(r['step_gain'])} of its height "
            f"(its analytic DC gain {fmt(d['kf_analytic_dc_gain'])}), so on a ramp it trails by "
            f"{fmt(r['ramp_lag_s'])} s on average; its RMSE against the true rate is "
            f"{fmt(r['rmse_deg_s'])} deg/s, the raw gyro's {fmt(rows['raw']['rmse_deg_s'])}."
            if "raw" in rows
            else f"The study's noise-state KF passes a step at {fmt(r['step_gain'])}."
        )
    filt = [k for k in rows if k != "raw"]
    if filt:
        best = min(filt, key=lambda k: rows[k]["rmse_deg_s"])
        b = rows[best]["rmse_deg_s"]
        if "raw" in rows and (
            rows["raw"]["rmse_deg_s"] <= b or fmt(b) == fmt(rows["raw"]["rmse_deg_s"])
        ):
            out.append(
                f"Over the whole record no filter is nearer the true rate than the raw gyro, to "
                f"the printed precision "
                f"(RMSE {fmt(rows['raw']['rmse_deg_s'])} deg/s; best filter {best}, "
                f"{fmt(b)} deg/s)."
            )
        else:
            out.append(
                f"Nearest the true rate over the whole record: {best} (RMSE {fmt(b)} deg/s)."
            )
    still = {k: r["rmse_by_signal_deg_s"]["still"] for k, r in rows.items()}
    quiet = min(still, key=lambda k: still[k])
    out.append(
        f"At rest the smallest RMSE is {quiet}'s ({fmt(still[quiet])} deg/s); a filter that is "
        "quiet at rest but scales the rate down has not removed noise, it has removed signal."
    )
    if "kf_rate" in rows:
        r = rows["kf_rate"]
        f_hi = d["frequencies_hz"][-1]
        out.append(
            f"The rate-state KF: step gain {fmt(r['step_gain'])}, settling {fmt(r['settling_s'])} "
            f"s, ramp lag {fmt(r['ramp_lag_s'])} s, gain {fmt(r['gain'][-1])} and phase "
            f"{fmt(r['phase_deg'][-1])} deg at {fmt(f_hi)} Hz; RMSE at rest "
            f"{fmt(r['rmse_by_signal_deg_s']['still'])} deg/s, over the record "
            f"{fmt(r['rmse_deg_s'])} deg/s."
        )
    if "pf" in rows and "kf" in rows:
        p, k = rows["pf"]["step_gain"], rows["kf"]["step_gain"]
        if abs(p - k) > band:
            out.append(
                f"The particle filter does not match the Kalman filter on moving data: step gain "
                f"{fmt(p)} against {fmt(k)} (its bootstrap particles, drawn from the noise "
                "state's prior, cannot reach a rate many noise sigmas away)."
            )
        else:
            out.append(f"The particle filter matches the Kalman filter: step gain {fmt(p)}.")
    return out


def conclusions(doc: dict[str, Any]) -> tuple[list[tuple[str, str]], dict[str, float]]:
    """The report's conclusions from the ``paper.json`` document ``doc``.

    Returns ``(sentences, derived)``: ``sentences`` a list of
    ``(section, text)`` (section ``"artificial"``, ``"static"`` or
    ``"dynamic"``), ``derived`` the figures computed for them (name to
    value), to be stored in ``doc["derived"]``.
    """
    derived: dict[str, float] = {}
    out: list[tuple[str, str]] = []
    if doc.get("artificial"):
        out += [("artificial", s) for s in _artificial(doc["artificial"], derived)]
    for name, c in (doc.get("static") or {}).get("channels", {}).items():
        out += [("static", s) for s in _static(name, c, derived)]
    dyn = doc.get("dynamic")
    if dyn and "rows" in dyn:
        out += [("dynamic", s) for s in _dynamic(dyn)]
    elif dyn:
        out.append(("dynamic", dyn["skipped"]))
    return out, derived


@dataclass(frozen=True)
class Block:
    """One piece of the report: ``kind`` h1/h2/p/ul/table/img/pre and its content."""

    kind: str
    text: str = ""
    items: tuple[str, ...] = ()
    header: tuple[str, ...] = ()
    rows: tuple[tuple[str, ...], ...] = ()


def _table1(name: str, c: dict[str, Any], published: dict[str, dict[str, float]]) -> Block:
    nu, bu = c["units"]["N"], c["units"]["B"]
    rows = []
    for k, t in c["table"].items():
        pub = published.get(k, {})
        nrm = c["normalised"][k]
        rows.append(
            (
                k,
                fmt(t["N"]),
                fmt(pub.get("N")),
                fmt(t["B"]),
                fmt(pub.get("B")),
                fmt(c["dc_gain"][k]),
                fmt(nrm["N"]),
                fmt(nrm["B"]),
            )
        )
    return Block(
        "table",
        text=f"Table I, {name}: ours beside {TEXTS['study']}",
        header=(
            "row",
            f"N ours [{nu}]",
            f"N study [{nu}]",
            f"B ours [{bu}]",
            f"B study [{bu}]",
            "DC gain",
            f"N / gain [{nu}]",
            f"B / gain [{bu}]",
        ),
        rows=tuple(rows),
    )


def _freq_table(d: dict[str, Any], key: str, title: str) -> Block:
    """Measured ``key`` per frequency for every row, the analytic value in brackets."""

    def cell(r: dict[str, Any], i: int) -> str:
        an = r[f"analytic_{key}"]
        return fmt(r[key][i]) + ("" if an is None else f" ({fmt(an[i])})")

    freqs = d["frequencies_hz"]
    return Block(
        "table",
        text=title,
        header=("row", *[f"{fmt(f)} Hz" for f in freqs]),
        rows=tuple((k, *[cell(r, i) for i in range(len(freqs))]) for k, r in d["rows"].items()),
    )


def _dyn_tables(d: dict[str, Any]) -> list[Block]:
    gains = _freq_table(
        d, "gain", "Gain (output/truth), measured (analytic where the filter is linear)"
    )
    phases = _freq_table(d, "phase_deg", "Phase [deg], measured (analytic)")
    time = Block(
        "table",
        text="Step, ramp and RMSE against the true rate",
        header=(
            "row",
            "model",
            "step gain",
            "rise [s]",
            "settling [s]",
            "ramp gain",
            "ramp lag [s]",
            "RMSE [deg/s]",
            "RMSE at rest [deg/s]",
        ),
        rows=tuple(
            (
                k,
                r["model"],
                fmt(r["step_gain"]),
                fmt(r["rise_s"]),
                fmt(r["settling_s"]),
                fmt(r["ramp_gain"]),
                fmt(r["ramp_lag_s"]),
                fmt(r["rmse_deg_s"]),
                fmt(r["rmse_by_signal_deg_s"]["still"]),
            )
            for k, r in d["rows"].items()
        ),
    )
    return [gains, phases, time]


def blocks(doc: dict[str, Any], figures: dict[str, list[str]]) -> list[Block]:
    """The report laid out; ``figures`` maps a section to its PNG file names (in DIR)."""
    sent, _ = conclusions(doc)
    out = [
        Block(
            "h1", f"imunoise paper: the experiments of {TEXTS['study']}, reproduced and examined"
        ),
        Block(
            "p",
            f"Static data: {doc['static']['source']}. Versions: "
            + ", ".join(f"{k} {v}" for k, v in doc["versions"].items())
            + ".",
        ),
        Block("h2", "Conclusions (computed from this run's numbers)"),
        Block("ul", items=tuple(s for _, s in sent)),
        Block("h2", TEXTS["exp2"]),
    ]
    for name, c in doc["static"]["channels"].items():
        out.append(_table1(name, c, doc["static"]["published"]))
        out += [Block("p", f"note: {n}") for n in c.get("notes", [])]
    out += [Block("img", f) for f in figures.get("static", [])]
    a = doc["artificial"]
    out += [
        Block("h2", TEXTS["exp1"]),
        Block(
            "table",
            text=f"RMSE against the truth over {a['runs']} runs ({TEXTS['interval']})",
            header=("filter", "RMSE", "interval low", "interval high"),
            rows=(
                ("kf", fmt(a["kf_rmse"]), fmt(a["kf_rmse_ci"][0]), fmt(a["kf_rmse_ci"][1])),
                ("pf", fmt(a["pf_rmse"]), fmt(a["pf_rmse_ci"][0]), fmt(a["pf_rmse_ci"][1])),
                (
                    "pf - kf",
                    fmt(a["pf_minus_kf_rmse"]),
                    fmt(a["pf_minus_kf_rmse_ci"][0]),
                    fmt(a["pf_minus_kf_rmse_ci"][1]),
                ),
            ),
        ),
    ]
    if a.get("sweep"):
        out.append(
            Block(
                "table",
                text=f"Particle-count sweep ({TEXTS['slope_reference']})",
                header=("particles", "PF RMSE", "rms distance from the KF mean"),
                rows=tuple(
                    (str(s["particles"]), fmt(s["pf_rmse"]), fmt(s["distance_to_kf"]))
                    for s in a["sweep"]
                ),
            )
        )
    out += [Block("img", f) for f in figures.get("artificial", [])]
    out.append(Block("h2", TEXTS["exp3"]))
    d = doc.get("dynamic")
    if d and "rows" in d:
        out.append(
            Block(
                "p",
                f"Sines of {fmt(d['sine_amplitude_deg_s'])} deg/s, steps of "
                f"{fmt(d['step_deg_s'])} deg/s and a ramp of {fmt(d['ramp_deg_s2'])} "
                f"({TEXTS['ramp_units']}) at {fmt(d['rate_hz'])} Hz, under the static noise "
                f"(std {fmt(d['noise_std_deg_s'])} deg/s). Noise-state model (the study's): "
                f"A = {fmt(d['noise_model']['A'][0][0])}, "
                f"Q = R = {fmt(d['noise_model']['Q'][0][0])} "
                f"{TEXTS['var_unit']}; the rate-state model adds a rate random walk of "
                f"{fmt(d['rate_walk_deg_s_per_sample'])} deg/s per sample. Settling band "
                f"{fmt(d['settling_band'])} of the step; {TEXTS['rise']}; "
                f"{TEXTS['units_dyn']}.",
            )
        )
        out += [Block("p", f"{k}: {r['description']}") for k, r in d["rows"].items()]
        out += _dyn_tables(d)
        out += [Block("img", f) for f in figures.get("dynamic", [])]
    elif d:
        out.append(Block("p", d["skipped"]))
    return out


def _md_cell(s: str) -> str:
    return s.replace("|", "\\|")


def markdown(bl: Sequence[Block]) -> str:
    """The blocks as Markdown (figures linked as files beside the report)."""
    lines: list[str] = []
    for b in bl:
        if b.kind == "h1":
            lines += [f"# {b.text}", ""]
        elif b.kind == "h2":
            lines += [f"## {b.text}", ""]
        elif b.kind == "p":
            lines += [b.text, ""]
        elif b.kind == "ul":
            lines += [*[f"- {i}" for i in b.items], ""]
        elif b.kind == "img":
            lines += [f"![{b.text}]({b.text})", ""]
        elif b.kind == "table":
            lines += [f"**{b.text}**", ""]
            lines.append("| " + " | ".join(_md_cell(h) for h in b.header) + " |")
            lines.append("|" + "---|" * len(b.header))
            lines += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in b.rows]
            lines.append("")
    return "\n".join(lines)


_STYLE = (
    "body{font-family:sans-serif;max-width:70em;margin:auto;padding:1em}"
    "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;padding:.2em .5em}"
    "th{background:#eee}img{max-width:100%}caption{font-weight:bold;text-align:left}"
)


def html(bl: Sequence[Block], folder: Path) -> str:
    """The blocks as one self-contained HTML page (figures from ``folder`` embedded, base64)."""
    e = _html.escape
    parts = [
        (
            f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>imunoise paper</title>"
            f"<style>{_STYLE}</style></head><body>"
        )
    ]
    for b in bl:
        if b.kind in {"h1", "h2", "p"}:
            parts.append(f"<{b.kind}>{e(b.text)}</{b.kind}>")
        elif b.kind == "ul":
            parts.append("<ul>" + "".join(f"<li>{e(i)}</li>" for i in b.items) + "</ul>")
        elif b.kind == "img":
            data = base64.b64encode((folder / b.text).read_bytes()).decode("ascii")
            parts.append(f"<p><img alt='{e(b.text)}' src='data:image/png;base64,{data}'></p>")
        elif b.kind == "table":
            head = "".join(f"<th>{e(h)}</th>" for h in b.header)
            body = "".join(
                "<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in b.rows
            )
            parts.append(f"<table><caption>{e(b.text)}</caption><tr>{head}</tr>{body}</table>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
