"""``imunoise model``: the steps through the command line, JSON schema, report, bad input."""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING

import numpy as np
import pytest
from scipy.signal import lfilter

from conftest import SHARED, need
from imunoise.cli import main

if TYPE_CHECKING:
    from pathlib import Path

ADIS = SHARED / "real" / "adis16405_calgary"
RATE = 100.0
FAST = ["--max-samples", "5000", "--arma-max", "1,1"]


def _simulated(tmp_path: Path, n: int = 20_000) -> Path:
    """AR(1) phi = 0.174 noise (rad/s) + a linear trend + a 2 Hz line (period 50 samples)."""
    rng = np.random.default_rng(0)
    t = np.arange(n) / RATE
    x = lfilter([1.0], [1.0, -0.174], 0.01 * rng.standard_normal(n))
    x += 0.05 + 1e-4 * t + 0.01 * np.sin(2 * np.pi * 2.0 * t)
    f = tmp_path / "sim.csv"
    np.savetxt(f, x)
    return f


def test_the_steps_find_what_was_put_in(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = _simulated(tmp_path)
    out = tmp_path / "m.json"
    report = tmp_path / "report"
    args = ["model", str(f), "--rate", "100", "--gyro-units", "rad/s", *FAST]
    assert main([*args, "--periodic", "regression", "--json", str(out), "--out", str(report)]) == 0
    text = capsys.readouterr().out
    assert "gx [rad/s], 20000 samples at 100 Hz" in text
    assert "(rad/s)^2 per sample (discrete)" in text
    doc = json.loads(out.read_text())
    ch = doc["channels"]["gx"]
    steps = [s["step"] for s in ch["preprocessing"]]
    assert steps == ["outliers", "bias", "detrend", "periodicity"]
    trend = ch["preprocessing"][2]
    assert trend["order"] == 1
    assert abs(trend["parameters"]["c1"] - 1e-4) < 4 * trend["stderr"]["c1"]
    per = ch["tests"]["periodicity"]
    assert per["significant"] is True
    assert per["period_s"] == pytest.approx(0.5, rel=1e-4)
    assert set(ch["tests"]) >= {"adf", "kpss", "normality", "periodicity", "ljung_box"}
    assert ch["tests"]["stationarity"]["verdict"] == "stationary"
    ar = ch["ar"]
    assert set(ar) >= {"order", "coefficients", "noise_variance", "criterion"}
    assert ar["order"] == 1
    assert ar["criterion"] == "pacf_cutoff"
    assert abs(ar["coefficients"][0] - 0.174) < 3 * ar["stderr"][0]
    assert ar["noise_variance"] == pytest.approx(1e-4, rel=0.05)
    assert ch["arma"]["order"] in ([1, 0], [0, 1], [1, 1])
    ss = ch["state_space"]
    assert set(ss) >= {"A", "H", "Q", "R", "x0", "P0"}
    assert ss["method"] == "ml"
    assert ss["H"] == [[1.0]]
    # The report: Markdown and three plots per channel.
    assert (report / "report.md").is_file()
    for name in ("gx_signal.png", "gx_periodogram.png", "gx_acf_pacf.png"):
        assert (report / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_study_mode_and_differencing_at_the_period(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = _simulated(tmp_path)
    out = tmp_path / "m.json"
    args = ["model", str(f), "--rate", "100", "--gyro-units", "rad/s", *FAST]
    assert main([*args, "--state-space", "study", "--r", "2e-4", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "differencing (1 - B^s)^1 at s = [50] samples" in text
    ch = json.loads(out.read_text())["channels"]["gx"]
    per = ch["preprocessing"][3]
    assert per["method"] == "difference"
    assert per["lags_samples"] == [50]
    assert per["n_out"] == 20_000 - 50
    ss = ch["state_space"]
    assert ss["method"] == "study"
    assert ss["R"] == [[2e-4]]
    assert ss["A"][0] == ch["ar"]["coefficients"]  # companion form, first row
    # Differencing at lag 50 doubles the white part of the noise.
    assert ss["Q"][0][0] == pytest.approx(2e-4, rel=0.08)


def test_a_random_walk_is_differenced(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "rw.csv"
    np.savetxt(f, np.cumsum(0.001 * np.random.default_rng(1).standard_normal(5_000)))
    out = tmp_path / "m.json"
    args = ["model", str(f), "--rate", "100", "--gyro-units", "rad/s", "--trend", "none"]
    assert main([*args, *FAST, "--periodic", "none", "--json", str(out)]) == 0
    ch = json.loads(out.read_text())["channels"]["gx"]
    assert ch["preprocessing"][-1] == {
        "step": "difference",
        "order": 1,
        "lag": 1,
        "n_in": 5000,
        "n_out": 4999,
    }
    assert ch["tests"]["stationarity_before_difference"]["verdict"] == "unit root"
    assert ch["ar"]["order"] == 0  # the steps of a random walk are white
    assert "difference    order 1" in capsys.readouterr().out


def test_the_real_adis16405_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # Recording 1, gyro X, the first 50,000 samples (500 s at 100 Hz).
    path = need(ADIS / "adis_16405_imu1.rda")
    out = tmp_path / "m.json"
    args = ["model", str(path), "--gyro-units", "deg/s", "--accel-units", "g", "--channel", "gx"]
    assert main([*args, "--first", "50000", *FAST, "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "gx [rad/s], 50000 samples at 100 Hz" in text
    ch = json.loads(out.read_text())["channels"]["gx"]
    # White noise of the ADIS16405 gyro: sd 0.38-0.5 deg/s at 100 Hz (data
    # README: ADEV(1 s) 2.3-2.8 deg/sqrt(h); datasheet 0.05 deg/s/sqrt(Hz)).
    sd = math.degrees(math.sqrt(ch["ar"]["noise_variance"]))
    assert (
        0.3 < sd / (math.sqrt(2) if ch["preprocessing"][-1]["step"] == "periodicity" else 1) < 0.6
    )
    assert 1 <= ch["ar"]["order"] <= 10
    assert abs(ch["tests"]["normality"]["skewness"]) < 0.1


@pytest.mark.parametrize(
    ("make", "extra", "message"),
    [
        (lambda: np.ones(3000), [], "channel gx: the periodicity test: the series is constant"),
        (lambda: np.arange(12.0) % 5, [], "needs at least 28 samples"),
        (lambda: np.random.default_rng(0).standard_normal(300), ["--ar-order", "200"], "order"),
        (
            lambda: np.random.default_rng(0).standard_normal(300),
            ["--channel", "ax"],
            "no channel ax",
        ),
        (
            lambda: np.random.default_rng(0).standard_normal(300),
            ["--arma-max", "two"],
            "--arma-max",
        ),
        (
            lambda: np.random.default_rng(0).standard_normal(300),
            ["--ar-order", "many"],
            "--ar-order",
        ),
        (lambda: np.random.default_rng(0).standard_normal(300), ["--r", "-1"], "--r -1"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    make: object,
    extra: list[str],
    message: str,
) -> None:
    f = tmp_path / "bad.csv"
    np.savetxt(f, make())  # type: ignore[operator]
    out = tmp_path / "m.json"
    report = tmp_path / "report"
    args = ["model", str(f), "--rate", "100", "--gyro-units", "rad/s", *FAST, *extra]
    assert main([*args, "--json", str(out), "--out", str(report)]) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if not line.startswith("warning:")]
    assert len(lines) == 1
    assert lines[0].startswith("error: ")
    assert message in lines[0]
    assert "Traceback" not in err
    assert not out.exists()
    assert not report.exists()
