"""The README's promises: its commands are the ones CI runs, its code runs."""

from __future__ import annotations

import doctest
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _commands() -> list[str]:
    return re.findall(r"```\n(pip install [^\n]+)\n```", README)


def test_exactly_two_setup_commands() -> None:
    cmds = _commands()
    assert len(cmds) == 2, cmds
    assert "imunoise" in cmds[0]
    assert "pytest" in cmds[1]


def test_ci_runs_the_readme_test_command() -> None:
    ci = (ROOT / ".ci" / "run").read_text()
    assert _commands()[1] in ci.splitlines()


def test_ci_runs_the_readme_run_command() -> None:
    # CI runs the run command's program (after the install it shares with the test
    # command) in a scratch folder, so the demo is checked on a fresh clone too.
    run = _commands()[0].split("&&", 1)[1].strip()
    ci = (ROOT / ".ci" / "run").read_text()
    assert any(line.strip().startswith(run) for line in ci.splitlines()), run


def test_python_tour_runs() -> None:
    (code,) = re.findall(r"```python\n(.*?)```", README, flags=re.DOTALL)
    exec(compile(code, "README.md", "exec"), {})  # noqa: S102


@pytest.mark.parametrize(
    "name",
    [
        "imunoise",
        "imunoise.allan",
        "imunoise.errors",
        "imunoise.simulate",
        "imunoise.statespace",
        "imunoise.noise",
        "imunoise.analysis",
        "imunoise.stream",
        "imunoise.preprocess",
        "imunoise.diagnostics",
        "imunoise.timeseries",
        "imunoise.report.model_plots",
        "imunoise._series",
        "imunoise.file_analysis",
        "imunoise.batch",
        "imunoise.recording",
        "imunoise.units",
        "imunoise.io",
        "imunoise.io._common",
        "imunoise.io.text",
        "imunoise.io.numpy_files",
        "imunoise.io.matlab",
        "imunoise.io.parquet",
        "imunoise.io.rosbag",
        "imunoise.io.rdata_files",
        "imunoise.io._series",
        "imunoise.io.mdf",
        "imunoise.io.can",
        "imunoise.filters",
        "imunoise.compare",
        "imunoise.paper",
        "imunoise.report.compare_plots",
        "imunoise.cli.denoise_cmd",
        "imunoise.cli.paths",
        "imunoise.dynamic",
        "imunoise.report.paper_report",
        "imunoise.io.chunks",
        "imunoise.io.stream_timing",
        "imunoise.stream_analysis",
    ],
)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
    assert result.attempted > 0
