"""The report of ``imunoise paper``: every number from paper.json, conclusions from the numbers."""

from __future__ import annotations

import copy
import json
import math
import re
from typing import TYPE_CHECKING, Any

import pytest

from imunoise.cli import main
from imunoise.dynamic import dynamic
from imunoise.paper import artificial
from imunoise.report.paper_report import conclusions

if TYPE_CHECKING:
    from pathlib import Path

_NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[+-]?\d+)?(?![\w])")


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("paper") / "rep"
    fast = ["--runs", "100", "--particles", "200", "--sweep", "10,100", "--out", str(out)]
    assert main(["paper", *fast]) == 0
    return out


def _walk(v: Any, numbers: list[float], strings: list[str], skip: bool = False) -> None:
    if isinstance(v, dict):
        for k, x in v.items():
            # The conclusions are what is checked: their words must not excuse their numbers.
            _walk(x, numbers, strings, skip=k == "conclusions")
    elif isinstance(v, list):
        for x in v:
            _walk(x, numbers, strings, skip)
    elif isinstance(v, bool):
        return
    elif isinstance(v, int | float):
        numbers.append(float(v))
    elif isinstance(v, str) and not skip:
        strings.append(v)


def _printed_tokens(text: str, strings: list[str]) -> list[str]:
    # Texts held in paper.json as strings (names, units, descriptions, versions, titles)
    # carry their own digits; remove them, longest first, and read what is left.
    for s in sorted(set(strings), key=len, reverse=True):
        if len(s) > 1:
            text = text.replace(s, " ")
    return _NUMBER.findall(text)


def _explained(token: str, numbers: list[float]) -> bool:
    x = float(token)
    # The half-unit in the last printed digit (4 significant digits, or an integer).
    mant = token.split("e", maxsplit=1)[0]
    dec = len(mant.split(".")[1]) if "." in mant else 0
    exp = int(token.split("e")[1]) if "e" in token else 0
    half = 0.5 * 10.0 ** (exp - dec) * (1 + 1e-9)
    return any(abs(v - x) <= half for v in numbers)


def _html_text(html: str) -> str:
    html = re.sub(r"<style>.*?</style>", " ", html, flags=re.DOTALL)
    html = re.sub(r"src='data:image/png;base64,[^']*'", " ", html)
    html = re.sub(r"<[^>]+>", " ", html)
    return html.replace("&#x27;", "'").replace("&amp;", "&").replace("&lt;", "<")


def test_every_number_in_the_report_is_in_paper_json(report: Path) -> None:
    doc = json.loads((report / "paper.json").read_text())
    numbers: list[float] = []
    strings: list[str] = []
    _walk(doc, numbers, strings)
    md = (report / "report.md").read_text()
    html = _html_text((report / "report.html").read_text())
    for name, text in (("report.md", md), ("report.html", html)):
        tokens = _printed_tokens(text, strings)
        assert len(tokens) > 200, name  # the tables and conclusions are there
        stray = [t for t in tokens if not _explained(t, numbers)]
        assert not stray, f"{name}: numbers not in paper.json: {stray[:20]}"
    # The conclusions are in the report verbatim, and they quote the run's numbers.
    for s in doc["conclusions"]:
        assert s in md
    a = doc["artificial"]
    assert f"{a['kf_rmse']:.4g}" in doc["conclusions"][0]
    # The derived figures are what they claim to be.
    st = doc["static"]
    pct = doc["derived"]["static_gz_kf_N_drop_pct"]
    assert pct == pytest.approx(100 * (1 - st["table"]["kf"]["N"] / st["table"]["raw"]["N"]))


def test_report_html_is_self_contained(report: Path) -> None:
    html = (report / "report.html").read_text()
    imgs = re.findall(r"<img [^>]*src='([^']*)'", html)
    assert len(imgs) >= 7  # Allan, traces, 3 of experiment 1, Bode, step
    assert all(s.startswith("data:image/png;base64,") for s in imgs)
    md = (report / "report.md").read_text()
    for f in re.findall(r"!\[[^]]*\]\(([^)]+)\)", md):
        assert (report / f).stat().st_size > 1000  # the Markdown's figures sit beside it
    doc = json.loads((report / "paper.json").read_text())
    dyn = doc["dynamic"]["rows"]
    assert set(dyn) == {"raw", "kf", "akf", "pf", "ma", "iir", "kf_rate"}
    # The study's noise-state KF scales a constant rate to its DC gain (0.5514, 0.5 %);
    # the rate-state KF keeps it (0.5 %).
    assert dyn["kf"]["step_gain"] == pytest.approx(doc["dynamic"]["kf_analytic_dc_gain"], rel=5e-3)
    assert dyn["kf_rate"]["step_gain"] == pytest.approx(1.0, abs=5e-3)
    assert any("Scale a constant rate down" in s and "kf " in s for s in doc["conclusions"])


def _doc(a: Any, dyn: Any = None) -> dict[str, Any]:
    return {
        "artificial": a.to_dict(),
        "static": {"channels": {}},
        "dynamic": None if dyn is None else dyn.to_dict(),
    }


def test_conclusions_follow_the_monte_carlo_numbers() -> None:
    # 1000 particles: the PF's RMSE is inside the KF's 95 % spread; 10 particles: it is far
    # outside (the PF's Monte Carlo error, 0.3 rms at N = 10, adds to the KF's).
    def text(particles: int) -> str:
        a = artificial(runs=100, particles=particles, sweep=(), seed=2)
        return " ".join(s for _, s in conclusions(_doc(a))[0])

    good, bad = text(1000), text(10)
    assert "inside the Monte Carlo 95 % spread" in good
    assert "outside the Monte Carlo 95 % spread" in bad
    assert "the PF is worse than the KF" in bad


def test_conclusions_follow_the_dynamic_numbers() -> None:
    rows = ("raw", "kf", "pf")
    a = artificial(runs=10, particles=50, sweep=(), seed=1)
    big = dynamic(rows=rows, particles=300)  # 10 deg/s: the bootstrap PF cannot follow
    small = dynamic(amplitude=0.2, step=0.2, ramp=0.05, rows=rows, particles=300)
    t_big = " ".join(s for _, s in conclusions(_doc(a, big))[0])
    t_small = " ".join(s for _, s in conclusions(_doc(a, small))[0])
    assert "does not match the Kalman filter on moving data" in t_big
    assert "The particle filter matches the Kalman filter" in t_small


def test_conclusions_say_when_the_dc_gain_does_not_explain_the_drop(report: Path) -> None:
    doc = json.loads((report / "paper.json").read_text())
    (name,) = doc["static"]["channels"]
    text = " ".join(s for _, s in conclusions(doc)[0])
    assert f"{name}, kf:" in text
    assert "the drop is explained by the DC gain" in text
    # A filter that removed noise and not just scaled the log: its normalised N below
    # raw's interval (edited numbers, as a filter of that kind would give).
    c = copy.deepcopy(doc)
    ch = c["static"]["channels"][name]
    ch["normalised"]["kf"]["N"] = 0.5 * ch["table"]["raw"]["N"]
    sentences, derived = conclusions(c)
    kf = next(s for _, s in sentences if s.startswith(f"{name}, kf:"))
    assert "the DC gain does not explain the whole drop" in kf
    assert derived[f"static_{name}_kf_N_norm_change_pct"] == pytest.approx(-50.0)
    assert math.isfinite(derived[f"static_{name}_kf_N_drop_pct"])
