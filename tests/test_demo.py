"""``imunoise demo``: the README's run command, on the built-in data, no files needed."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import pytest

from imunoise.cli import main
from imunoise.paper import PUBLISHED

if TYPE_CHECKING:
    from pathlib import Path


def test_demo_runs_paper_and_prints_the_analysis_and_table_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)  # its default folder is ./imunoise-demo
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    # The analyze table of the raw built-in gyro (its N is the study's raw 1.426
    # deg/sqrt(h) within 2 %; 0.5 h at 100 Hz) ...
    assert "N angle random walk" in out
    # ... Table I beside the study's published numbers ...
    assert "Table I, gz: ours beside Hu (2019)" in out
    assert f"{PUBLISHED['kf']['N']:.4g}" in out
    assert f"{PUBLISHED['pf']['N']:.4g}" in out
    # ... and where the report is.
    rep = tmp_path / "imunoise-demo"
    assert str((rep / "report.html").resolve()) in out
    doc = json.loads((rep / "paper.json").read_text())
    assert doc["static"]["table"]["raw"]["N"] == pytest.approx(1.426, rel=0.02)
    assert doc["artificial"]["runs"] == 200
    assert "rows" in doc["dynamic"]
    assert (rep / "report.md").stat().st_size > 1000
