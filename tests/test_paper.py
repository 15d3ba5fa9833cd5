"""``imunoise.paper`` and ``imunoise paper``: Monte Carlo figures, Table I, the report."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import numpy as np
import pytest

from imunoise.cli import main
from imunoise.paper import PUBLISHED, artificial

if TYPE_CHECKING:
    from pathlib import Path


def test_monte_carlo_kf_beats_measurement_and_pf_converges() -> None:
    a = artificial(runs=100, particles=300, sweep=(10, 100, 1000), seed=3)
    assert a.runs == 100
    # The KF's RMSE is below the measurement noise std (1): its whole interval is.
    assert a.kf_rmse_ci[1] < a.measurement_std
    # Stationary AR(1) in noise, Q = R = 1: the steady-state posterior std is
    # sqrt(K R) = sqrt(0.5038) = 0.710; the 100-step RMSE is near it (start-up: 2 %).
    assert a.kf_rmse == pytest.approx(0.710, rel=0.02)
    # The PF matches the KF within the Monte Carlo spread of the RMSE ...
    half = (a.kf_rmse_ci[1] - a.kf_rmse_ci[0]) / 2
    assert abs(a.pf_rmse - a.kf_rmse) < half
    # ... cannot beat it (the paired difference is not below 0 beyond its interval) ...
    assert a.difference_ci[1] > 0
    # ... and converges to it as N^-1/2: the log-log slope of the distance, +- 0.1.
    d = [s.distance_to_kf for s in a.sweep]
    slope = np.log(d[-1] / d[0]) / np.log(1000 / 10)
    assert slope == pytest.approx(-0.5, abs=0.1)
    assert d[0] > d[1] > d[2]


def test_seeds_repeat_and_differ() -> None:
    a = artificial(runs=10, particles=50, sweep=(), seed=5)
    b = artificial(runs=10, particles=50, sweep=(), seed=5)
    c = artificial(runs=10, particles=50, sweep=(), seed=6)
    assert a.pf_rmse == b.pf_rmse
    assert a.kf_rmse != c.kf_rmse


def test_cli_paper_on_a_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rng = np.random.default_rng(0)
    f = tmp_path / "gyro.csv"
    np.savetxt(f, 2e-3 * rng.standard_normal(20_000))  # white rate, rad/s, 100 Hz
    out = tmp_path / "rep"
    args = ["paper", "--data", str(f), "--rate", "100", "--gyro-units", "rad/s"]
    fast = ["--particles", "100", "--runs", "100", "--sweep", "10,100", "--out", str(out)]
    assert main([*args, *fast]) == 0
    text = capsys.readouterr().out
    assert "Table I, gx: ours beside Hu (2019)" in text
    doc = json.loads((out / "paper.json").read_text())
    art, st = doc["artificial"], doc["static"]
    assert art["runs"] == 100
    assert len(art["sweep"]) == 2
    assert st["published"] == PUBLISHED
    assert set(st["table"]) == {"raw", "kf", "akf", "pf", "ma", "iir"}
    # White noise: the AR(1) fit finds A ~ 0, so the study's Q = R makes K = 1/2 and the
    # KF output is half the log: its N is half the raw N (3 %) and normalised it is raw.
    raw_n = st["table"]["raw"]["N"]
    assert st["dc_gain"]["kf"] == pytest.approx(0.5, abs=0.02)
    assert st["table"]["kf"]["N"] == pytest.approx(st["dc_gain"]["kf"] * raw_n, rel=0.03)
    assert st["normalised"]["kf"]["N"] == pytest.approx(raw_n, rel=0.03)
    # The conclusions quote this run's numbers.
    assert f"{art['kf_rmse']:.4g}" in " ".join(doc["conclusions"])
    assert (out / "report.md").exists()
    assert (out / "artificial_sweep.png").stat().st_size > 1000


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--sweep", "10,x"], "--sweep"),
        (["--runs", "1"], "--runs"),
        (["--filters", ""], "--filters"),
    ],
)
def test_cli_paper_bad_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    out = tmp_path / "rep"
    assert main(["paper", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("error:")
    assert message in err[-1]
    assert not out.exists()


def test_cli_paper_bad_data(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "empty.csv"
    f.write_text("")
    out = tmp_path / "rep"
    assert main(["paper", "--data", str(f), "--rate", "100", "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1].startswith("error:")
    assert not out.exists()
