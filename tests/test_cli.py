"""The command line: runs through the API, errors without tracebacks."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from typing import TYPE_CHECKING

import numpy as np
import pytest

from imunoise.cli import main

if TYPE_CHECKING:
    from pathlib import Path


def test_allan_on_the_simulated_gyro(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    assert main(["allan", "--taus", "octave", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "OADEV [deg/s]" in text
    assert "tau [s]" in text
    doc = json.loads(out.read_text())
    (ch,) = doc["channels"].values()
    assert doc["unit"] == "deg/s"
    # ARW 1.426 deg/sqrt(h) = 0.02377 deg/sqrt(s): ADEV(1 s) is about that
    # (plus the bias-instability floor, 0.664 * 16.726/3600 = 0.0031 deg/s).
    tau = np.array(ch["tau_s"])
    adev = np.array(ch["adev"])
    i = int(np.argmin(abs(tau - 1.28)))
    expect = np.sqrt((1.426 / 60) ** 2 / tau[i] + (0.664 * 16.726 / 3600) ** 2)
    assert adev[i] == pytest.approx(expect, rel=0.1)


def test_allan_on_a_file_with_columns(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rng = np.random.default_rng(0)
    data = rng.standard_normal((5000, 2)) * [1.0, 3.0]
    f = tmp_path / "log.csv"
    np.savetxt(f, data, delimiter=",")
    before = f.read_bytes()
    assert (
        main(
            [
                "allan",
                str(f),
                "--rate",
                "50",
                "--columns",
                "1",
                "--gyro-units",
                "rad/s",
                "--taus",
                "0.02,0.2",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert f"{f} gy" in text  # headerless: columns 0 and 1 are gx and gy
    assert "OADEV [rad/s]" in text
    assert f.read_bytes() == before  # the input is never touched


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["allan", "missing.csv", "--rate", "10"], "missing.csv: no such file"),
        (["allan", "{csv}"], "give the sample rate with rate= (--rate HZ)"),
        (["allan", "{csv}", "--rate", "-5"], "not a positive finite number"),
        (["allan", "{csv}", "--rate", "10", "--taus", "0.01"], "below the sample period"),
        (["allan", "{csv}", "--rate", "10", "--taus", "fast"], "--taus 'fast'"),
        (["allan", "{nan}", "--rate", "10"], "sample 3 is NaN"),
    ],
)
def test_errors_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    csv = tmp_path / "ok.csv"
    np.savetxt(csv, np.zeros(100))
    nan = tmp_path / "nan.csv"
    nan.write_text("0\n0\n0\nnan\n0\n0\n")
    args = [a.format(csv=csv, nan=nan) for a in args]
    assert main(args) == 2
    err = capsys.readouterr().err
    # Guesses the reader made come first as "warning:" lines; the error is one line.
    lines = [ln for ln in err.splitlines() if not ln.startswith("warning: ")]
    assert len(lines) == 1
    assert lines[0].startswith("error: ")
    assert message in err
    assert "Traceback" not in err


@pytest.mark.parametrize("entry", ["script", "module"])
def test_console_script_exit_status(tmp_path: Path, entry: str) -> None:
    script = shutil.which("imunoise")
    if entry == "script" and script is None:
        pytest.skip("the imunoise console script is not on PATH")
    cmd = [script] if entry == "script" else [sys.executable, "-m", "imunoise"]
    p = subprocess.run(
        [*cmd, "allan", str(tmp_path / "none.npy"), "--rate", "1"],  # type: ignore[list-item]
        capture_output=True,
        text=True,
        check=False,
    )
    assert p.returncode == 2
    assert "no such file" in p.stderr
    assert "Traceback" not in p.stderr


def test_json_is_not_half_written(tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    out.write_text("old")
    # An error before writing leaves the old file as it was.
    assert main(["allan", str(tmp_path / "none.csv"), "--rate", "1", "--json", str(out)]) == 2
    assert out.read_text() == "old"
    assert not list(tmp_path.glob(".r.json.*"))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["demo", "--out", "{file}"], "is a file, not a folder; give a folder path"),
        (["paper", "--out", "{file}/sub"], "is a file, so"),
        (["analyze", "x.csv", "--out", "{file}"], "is a file, not a folder"),
        (["denoise", "x.csv", "--filter", "kf", "--out", "{dir}"], "is a folder; give a file path"),
    ],
)
def test_output_paths_are_checked_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    f = tmp_path / "taken"
    f.write_text("keep me")
    argv = [a.format(file=f, dir=tmp_path) for a in args]
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
    assert f.read_text() == "keep me"


def test_writing_under_a_file_says_so(tmp_path: Path) -> None:
    from imunoise.errors import InvalidParameterError
    from imunoise.report.files import write_text

    f = tmp_path / "taken"
    f.write_text("")
    with pytest.raises(InvalidParameterError, match=r"is a file, not a folder"):
        write_text(f / "report.md", "x")


def test_every_command_is_listed_and_each_loads_alone(capsys: pytest.CaptureFixture[str]) -> None:
    from imunoise.cli.parser import COMMANDS

    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    listing = capsys.readouterr().out
    for name in COMMANDS:
        assert name in listing
        with pytest.raises(SystemExit) as e:
            main([name, "--help"])
        assert e.value.code == 0
        assert f"usage: imunoise {name}" in capsys.readouterr().out
    assert main([]) == 2


def test_analyze_does_not_load_the_plotting_stack() -> None:
    # Only the command asked for is imported: analyze's arguments come
    # without compare's matplotlib or model's statsmodels.
    code = (
        "import sys; from imunoise.cli.parser import build_parser; "
        "build_parser('analyze').parse_args(['analyze', 'x.csv']); "
        "print(sorted(m for m in ('matplotlib', 'statsmodels', 'dask') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_reading_a_plain_csv_does_not_load_pyarrow(tmp_path: Path) -> None:
    # pyarrow's CSV reader is the fallback for quoted fields only; the core
    # parser reads the rest, so `imunoise analyze log.csv` skips its import.
    log = tmp_path / "log.csv"
    log.write_text("t,gx\n" + "".join(f"{i / 100},{(i % 7) * 1e-3}\n" for i in range(500)))
    code = (
        f"import sys, imunoise; r = imunoise.read({str(log)!r}); "
        "print(r.values.shape, 'pyarrow' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(500, 1) False"
