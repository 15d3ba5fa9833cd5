"""``imunoise.compare`` and ``imunoise compare``: DC gains, baselines, normalisation, the CLI."""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING

import numpy as np
import pytest
from scipy.signal import lfilter

import imunoise
from imunoise import StateSpace
from imunoise.cli import main
from imunoise.compare import (
    compare_channel,
    kalman_dc_gain,
    lowfreq_dc_gain,
    matched_bandwidth,
    moving_average,
    run_filters,
)
from imunoise.errors import InvalidParameterError

if TYPE_CHECKING:
    from pathlib import Path

RATE = 100.0


def _riccati_gain(a: float, q: float, r: float) -> float:
    """Steady-state Kalman gain of a scalar AR(1) in noise, from the quadratic of P^-."""
    b = r * (1.0 - a * a) - q
    p = (-b + math.sqrt(b * b + 4.0 * q * r)) / 2.0
    return p / (p + r)


@pytest.mark.parametrize(("a", "q", "r"), [(0.174, 1.0, 1.0), (0.9, 0.1, 1.0), (0.5, 2.0, 0.3)])
def test_kalman_dc_gain_is_its_closed_form(a: float, q: float, r: float) -> None:
    model = StateSpace.ar([a], q=q, r=r)
    k = _riccati_gain(a, q, r)
    assert kalman_dc_gain(model) == pytest.approx(k / (1.0 - (1.0 - k) * a), rel=1e-9)
    bw = matched_bandwidth(model)
    assert bw.gain == pytest.approx(k, rel=1e-9)
    assert bw.pole == pytest.approx((1.0 - k) * a, rel=1e-9)
    # The filter itself, fed a constant, settles at g times it.
    x = imunoise.KalmanFilter(model).filter(np.full(2000, 3.0)).x[-1, 0]
    assert x == pytest.approx(3.0 * kalman_dc_gain(model), rel=1e-9)


def test_the_study_model_has_dc_gain_055() -> None:
    # EVALUATION.md section 2: A = 0.174, Q = R gives a low-pass of DC gain about 0.55.
    assert kalman_dc_gain(StateSpace.ar([0.174], q=1.0, r=1.0)) == pytest.approx(0.5514, abs=1e-4)


@pytest.mark.parametrize("length", [1, 4, 16])
def test_moving_average_gain_one_and_white_noise_reduction(length: int) -> None:
    assert np.allclose(moving_average(np.full(100, 2.5), length), 2.5, rtol=0, atol=1e-12)
    z = np.random.default_rng(length).standard_normal(400_000)
    y = moving_average(z, length)[length:]
    # Sample std falls by sqrt(L) (variance sigma^2 / L), 1 % tolerance (n = 4e5).
    assert np.std(y) * math.sqrt(length) == pytest.approx(1.0, rel=0.01)
    # ADEV at tau0: y[k+1] - y[k] = (z[k+1] - z[k+1-L]) / L, so it falls by L exactly
    # in expectation (by sqrt(2)/sqrt(2) = 1 for L = 1); 1.5 % tolerance.
    r = imunoise.allan(y, RATE, taus=[1.0 / RATE, 10.0], ci=None)
    r0 = imunoise.allan(z, RATE, taus=[1.0 / RATE, 10.0], ci=None)
    assert r.adev[0] * length / r0.adev[0] == pytest.approx(1.0, rel=0.015)
    # At tau >> L tau0 the averaged white noise keeps its ADEV (DC gain 1): 5 %.
    assert r.adev[1] / r0.adev[1] == pytest.approx(1.0, rel=0.05)


def test_lowfreq_gain_of_linear_filters() -> None:
    z = np.random.default_rng(0).standard_normal(50_000)
    assert lowfreq_dc_gain(z, -1.7 * z) == pytest.approx(-1.7, rel=1e-12)
    # h_d = 0.2 * 0.6^d: DC gain 0.5; for white input and blocks of m = 100 the estimate's
    # expectation is sum h_d (1 - d/m) = 0.5 - 0.2 * 0.6 / 0.4^2 / 100 = 0.4925; 0.5 %.
    y = lfilter([0.2], [1.0, -0.6], z)
    assert lowfreq_dc_gain(z, y) == pytest.approx(0.4925, rel=0.005)
    with pytest.raises(InvalidParameterError, match="shapes"):
        lowfreq_dc_gain(z, y[:-1])


def _ar_log(n: int = 30_000, seed: int = 1) -> np.ndarray:
    """The study's model with known truth: AR(1) phi = 0.174 state + equal white noise, rad/s."""
    rng = np.random.default_rng(seed)
    x = lfilter([1.0], [1.0, -0.174], 1e-3 * rng.standard_normal(n))
    return x + 1e-3 * rng.standard_normal(n)


def test_pure_scaling_normalised_has_the_raw_terms() -> None:
    z = _ar_log()
    c = compare_channel(z, RATE, filters=("kf",), extra={"half": lambda v: 0.5 * v})
    raw, half = c.rows["raw"], c.rows["half"]
    assert half.dc_gain == pytest.approx(0.5, rel=1e-12)
    assert half.N.value == pytest.approx(0.5 * raw.N.value, rel=1e-6)
    assert half.N_norm.value == pytest.approx(raw.N.value, rel=1e-6)


def test_normalised_kalman_output_matches_raw_at_long_tau() -> None:
    z = _ar_log(60_000)
    model = StateSpace.ar([0.174], q=1e-6, r=1e-6)  # the truth
    c = compare_channel(z, RATE, filters=("kf", "pf", "ma", "iir"), model=model, particles=300)
    raw, kf, pf = c.rows["raw"], c.rows["kf"], c.rows["pf"]
    g = kalman_dc_gain(model)
    assert kf.dc_gain == pytest.approx(g, rel=1e-12)
    # The PF's measured gain is the KF's (it converges to the KF): 2 %.
    assert pf.dc_gain == pytest.approx(g, rel=0.02)
    # The table's "reduction" of N is the scaling: N(kf) ~ g N(raw), and N/g ~ N(raw),
    # inside 3 % (the filter reshapes only the shortest taus).
    assert kf.N.value == pytest.approx(g * raw.N.value, rel=0.03)
    assert kf.N_norm.value == pytest.approx(raw.N.value, rel=0.03)
    # At long tau the normalised output's ADEV is the raw ADEV: the same data, 1 %.
    tau = np.asarray(raw.allan.tau)
    i = int(np.argmin(np.abs(tau - 10.0)))
    ratio = kf.allan.adev[i] / g / raw.allan.adev[i]
    assert ratio == pytest.approx(1.0, rel=0.01)
    # Baselines have unit DC gain and keep N (to 3 %).
    for k in ("ma", "iir"):
        assert c.rows[k].dc_gain == 1.0
        assert c.rows[k].N.value == pytest.approx(raw.N.value, rel=0.03)


def test_run_filters_rejects_unknown() -> None:
    with pytest.raises(InvalidParameterError, match="unknown filter"):
        run_filters(np.zeros(10), StateSpace.ar([0.1], 1.0, 1.0), ("kalman",))


def _csv(tmp_path: Path) -> Path:
    f = tmp_path / "gyro.csv"
    np.savetxt(f, _ar_log(20_000))
    return f


def test_cli_json_schema(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = _csv(tmp_path)
    out, rep = tmp_path / "c.json", tmp_path / "rep"
    args = ["compare", str(f), "--rate", "100", "--gyro-units", "rad/s", "--particles", "200"]
    assert main([*args, "--json", str(out), "--out", str(rep)]) == 0
    text = capsys.readouterr().out
    assert "N [deg/sqrt(h)]" in text
    assert "B [deg/h]" in text
    doc = json.loads(out.read_text())
    ch = doc["channels"]["gx"]
    assert set(ch["table"]) == {"raw", "kf", "akf", "pf", "ma", "iir"}
    assert set(ch["table"]["kf"]) == {"N", "B", "N_ci", "B_ci"}
    assert set(ch["normalised"]["pf"]) >= {"N", "B"}
    assert ch["dc_gain"]["raw"] == 1.0
    model = StateSpace.ar(ch["model"]["A"][0], q=ch["model"]["Q"][0][0], r=ch["model"]["R"][0][0])
    assert ch["dc_gain"]["kf"] == pytest.approx(kalman_dc_gain(model), rel=1e-12)
    lo, hi = ch["table"]["raw"]["N_ci"]
    assert lo < ch["table"]["raw"]["N"] < hi
    assert {p.name for p in rep.iterdir()} == {"gx_allan.png", "gx_traces.png", "compare.md"}


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--filters", "kf,foo"], "--filters"),
        (["--particles", "0"], "--particles"),
        (["--ci", "1.5"], "--ci"),
    ],
)
def test_cli_bad_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    f = _csv(tmp_path)
    out = tmp_path / "c.json"
    args = ["compare", str(f), "--rate", "100", "--gyro-units", "rad/s", "--json", str(out)]
    assert main([*args, *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("error:")
    assert message in err[0]
    assert "Traceback" not in err[0]
    assert not out.exists()


def test_cli_bad_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    short = tmp_path / "short.csv"
    np.savetxt(short, np.zeros(20) + 1e-3 * np.arange(20))
    out = tmp_path / "c.json"
    for f in (empty, short, tmp_path / "missing.csv"):
        args = ["compare", str(f), "--rate", "100", "--gyro-units", "rad/s", "--json", str(out)]
        assert main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err[-1].startswith("error:")
        assert not out.exists()
