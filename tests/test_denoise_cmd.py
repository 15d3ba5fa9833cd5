"""``imunoise denoise``: the written columns against the filters, each format, bad input."""

from __future__ import annotations

import json
import re
from typing import TYPE_CHECKING

import numpy as np
import pyarrow.parquet as pq
import pytest

from imunoise.cli import main
from imunoise.filters import KalmanFilter
from imunoise.statespace import StateSpace
from imunoise.timeseries import fit_ar_noise

if TYPE_CHECKING:
    from pathlib import Path

RATE = 100.0
N = 3000
PHI, Q, R = 0.9, 1e-6, 1e-5  # AR(1) state and white sensor noise, (rad/s)^2 per sample
BIAS = (2e-3, -1e-3)  # rad/s, gx and gy


def _truth(seed: int = 0) -> np.ndarray:
    """(N, 2) AR(1) states of two gyro axes, rad/s (zero mean)."""
    rng = np.random.default_rng(seed)
    x = np.zeros((N, 2))
    w = np.sqrt(Q) * rng.standard_normal((N, 2))
    x[0] = np.sqrt(Q / (1 - PHI**2)) * rng.standard_normal(2)
    for t in range(1, N):
        x[t] = PHI * x[t - 1] + w[t]
    return x


def _log(tmp_path: Path, *, nan_at: int | None = None) -> tuple[Path, np.ndarray]:
    """A CSV log t, gx, gy (rad/s, units row) of truth + bias + noise; returns it and the truth."""
    x = _truth()
    z = x + np.array(BIAS) + np.sqrt(R) * np.random.default_rng(1).standard_normal((N, 2))
    if nan_at is not None:
        z[nan_at, 0] = np.nan
    t = np.arange(N) / RATE
    rows = "\n".join(",".join(repr(float(v)) for v in row) for row in np.column_stack([t, z]))
    f = tmp_path / "log.csv"
    f.write_text(f"t,gx,gy\ns,rad/s,rad/s\n{rows}\n")
    return f, x


def _fit(z: np.ndarray) -> StateSpace:
    """The ML AR(1) + noise model of the mean-removed channel, fitted on unit scale."""
    y = z - z.mean()
    s = float(np.std(y))
    fit = fit_ar_noise(y / s, 1)
    # Known truth: the state's phi and the two variances are recovered.
    assert abs(fit.coefficients[0] - PHI) < 4 * fit.stderr[0]
    assert abs(fit.r * s**2 - R) < 4 * fit.r_stderr * s**2
    return StateSpace.ar(list(fit.coefficients), q=fit.q * s**2, r=fit.r * s**2)


def _kf(z: np.ndarray, model: StateSpace) -> np.ndarray:
    """What the command must write: the Kalman filter of the mean-removed channel, mean back."""
    m = float(np.mean(z))
    r = KalmanFilter(model).filter(z - m)
    return r.x[:, 0] + m


def test_kf_column_is_the_kalman_filter_of_the_fitted_model(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f, truth = _log(tmp_path)
    out = tmp_path / "den.npy"
    assert main(["denoise", str(f), "--filter", "kf", "--out", str(out)]) == 0
    data = np.load(out)
    assert data.shape == (N, 5)  # t, gx, gy, gx_kf, gy_kf
    raw = np.loadtxt(f, delimiter=",", skiprows=2)
    np.testing.assert_array_equal(data[:, :3], raw)  # the original columns, unchanged
    for j in (0, 1):
        z = raw[:, 1 + j]
        model = _fit(z)
        np.testing.assert_allclose(data[:, 3 + j], _kf(z, model), rtol=0, atol=1e-12)
        # Known truth: the filter's error is smaller than the sensor's (sqrt(R)).
        err_in = np.std(z - BIAS[j] - truth[:, j])
        err_kf = np.std(data[:, 3 + j] - BIAS[j] - truth[:, j])
        assert err_kf < 0.6 * err_in
        assert abs(np.mean(data[:, 3 + j]) - np.mean(z)) < 1e-4  # mean added back
    text = capsys.readouterr().out
    assert "gx [rad/s], 3000 samples at 100 Hz" in text
    assert "AR(1) state + white noise, ML fit on 3000 samples" in text
    assert "(rad/s)^2 (discrete, per sample)" in text
    assert "sum of the steady-state impulse response" in text
    assert "log-likelihood" in text


def test_dc_gain_printed_is_the_steady_state_filters_and_matches_a_long_step(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f, _ = _log(tmp_path)
    model = StateSpace.ar([0.5], q=1e-6, r=1e-6)
    mfile = tmp_path / "model.json"
    mfile.write_text(json.dumps(model.to_dict()))
    out = tmp_path / "den.npy"
    assert main(["denoise", str(f), "--model", str(mfile), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    gains = [float(g) for g in re.findall(r"DC gain ([0-9.e+-]+) \(sum", text)]
    assert len(gains) == 2
    k = float(KalmanFilter(model).gain[0, 0])  # scalar: K / (1 - (1 - K) A)
    assert gains[0] == pytest.approx(k / (1 - (1 - k) * 0.5), rel=1e-3)
    # The sum of the impulse response is the steady output on a unit step.
    step = KalmanFilter(model).filter(np.ones(500)).x[-1, 0]
    assert gains[0] == pytest.approx(step, rel=1e-3)


def test_all_filters_pf_agrees_with_kf_and_csv_round_trips(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f, _ = _log(tmp_path)
    out = tmp_path / "den.csv"
    args = ["denoise", str(f), "--filter", "all", "--particles", "4000", "--out", str(out)]
    assert main(args) == 0
    lines = out.read_text().splitlines()
    names = ["t", "gx", "gy", "gx_kf", "gx_akf", "gx_pf", "gy_kf", "gy_akf", "gy_pf"]
    assert lines[0].split(",") == names
    assert lines[1].split(",") == ["s"] + ["rad/s"] * 8
    data = np.loadtxt(out, delimiter=",", skiprows=2)
    raw = np.loadtxt(f, delimiter=",", skiprows=2)
    np.testing.assert_array_equal(data[:, :3], raw)  # CSV written at full precision
    for j, base in ((0, 3), (1, 6)):
        z = raw[:, 1 + j]
        model = _fit(z)
        kf = KalmanFilter(model).filter(z - z.mean())
        np.testing.assert_allclose(data[:, base], kf.x[:, 0] + z.mean(), rtol=0, atol=1e-12)
        # The particle filter's Monte Carlo error of the posterior mean is about
        # sqrt(P / ESS) <= sqrt(P / 2000) = 0.022 sqrt(P): bound its rms at 0.1 sqrt(P).
        sd = np.sqrt(kf.P[:, 0, 0])
        rms = np.sqrt(np.mean(((data[:, base + 2] - data[:, base]) / sd) ** 2))
        assert rms < 0.1
        # The adaptive filter starts from the true-ish R: it stays near the KF.
        assert np.std(data[:, base + 1] - data[:, base]) < 0.5 * np.std(z - data[:, base])
    # The particle filter's DC gain, measured on a step, is the Kalman filter's exact one
    # (a linear Gaussian model); the mean of 1000 steps leaves well under 0.02 of error.
    text = capsys.readouterr().out
    kf_gain = [float(g) for g in re.findall(r"DC gain ([0-9.e+-]+) \(sum", text)]
    pf_gain = [float(g) for g in re.findall(r"pf .*DC gain ([0-9.e+-]+) \(measured", text)]
    assert len(kf_gain) == len(pf_gain) == 2
    np.testing.assert_allclose(pf_gain, kf_gain, rtol=0, atol=0.02)


def test_parquet_output_and_a_model_json_per_channel(tmp_path: Path) -> None:
    f, _ = _log(tmp_path)
    models = {
        "gx": StateSpace.ar([0.8], q=2e-6, r=1e-5),
        "gy": StateSpace.ar([0.5, 0.2], q=1e-6, r=2e-5),  # an AR(2) state
    }
    mfile = tmp_path / "model.json"
    mfile.write_text(
        json.dumps({"channels": {n: {"state_space": m.to_dict()} for n, m in models.items()}})
    )
    out = tmp_path / "den.parquet"
    assert main(["denoise", str(f), "--model", str(mfile), "--out", str(out)]) == 0
    table = pq.read_table(out)
    assert table.column_names == ["t", "gx", "gy", "gx_kf", "gy_kf"]
    assert table.schema.field("gx_kf").metadata == {b"unit": b"rad/s"}
    assert table.schema.field("t").metadata == {b"unit": b"s"}
    raw = np.loadtxt(f, delimiter=",", skiprows=2)
    for j, n in enumerate(("gx", "gy")):
        got = table.column(f"{n}_kf").to_numpy()
        np.testing.assert_allclose(got, _kf(raw[:, 1 + j], models[n]), rtol=0, atol=1e-12)


def test_the_json_of_imunoise_model_is_a_model_file(tmp_path: Path) -> None:
    f, _ = _log(tmp_path)
    mjson = tmp_path / "model.json"
    fast = ["--max-samples", "3000", "--arma-max", "0,0", "--outliers", "none", "--trend", "none"]
    assert main(["model", str(f), *fast, "--json", str(mjson)]) == 0
    doc = json.loads(mjson.read_text())
    out = tmp_path / "den.npy"
    assert main(["denoise", str(f), "--model", str(mjson), "--out", str(out)]) == 0
    data = np.load(out)
    raw = np.loadtxt(f, delimiter=",", skiprows=2)
    for j, n in enumerate(("gx", "gy")):
        ss = doc["channels"][n]["state_space"]
        model = StateSpace(ss["A"], ss["H"], ss["Q"], ss["R"], ss["x0"], ss["P0"])
        np.testing.assert_allclose(data[:, 3 + j], _kf(raw[:, 1 + j], model), rtol=0, atol=1e-12)


def test_a_near_zero_r_is_flagged_for_the_particle_filter(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # As the ML fit finds on quantized gyro logs: all the noise in Q, R ~ 0.
    f, _ = _log(tmp_path)
    mfile = tmp_path / "model.json"
    mfile.write_text(json.dumps(StateSpace.ar([0.2], q=1e-5, r=1e-16).to_dict()))
    out = tmp_path / "den.npy"
    args = ["denoise", str(f), "--model", str(mfile), "--filter", "pf", "--particles", "100"]
    assert main([*args, "--out", str(out)]) == 0
    assert capsys.readouterr().out.count("nearly 0 against the channel's variance") == 2
    mfile.write_text(json.dumps(StateSpace.ar([0.2], q=1e-5, r=1e-5).to_dict()))
    assert main([*args, "--out", str(out)]) == 0
    assert "nearly 0" not in capsys.readouterr().out


def test_auto_model_finds_the_order_by_pacf(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A nearly noise-free AR(2): the PACF cuts off after lag 2, the ML fit finds phi.
    rng = np.random.default_rng(5)
    phi = (0.5, 0.3)
    x = np.zeros(2000)
    for t in range(2, x.size):
        x[t] = phi[0] * x[t - 1] + phi[1] * x[t - 2] + 1e-3 * rng.standard_normal()
    z = x + 1e-5 * rng.standard_normal(x.size)
    f = tmp_path / "ar2.csv"
    f.write_text(
        "t,gz\ns,rad/s\n" + "\n".join(f"{k / RATE!r},{float(v)!r}" for k, v in enumerate(z))
    )
    out = tmp_path / "den.npy"
    assert main(["denoise", str(f), "--model", "auto", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "AR(2) (PACF cut-off at 2) state + white noise" in text
    m = re.search(r"A\[0\] = \[([-0-9.e]+), ([-0-9.e]+)\] \(AR\(2\) companion form\)", text)
    assert m is not None
    # The ML fit's standard errors of phi on this series are 0.056 and 0.042
    # (the measurement-noise term makes them wider than OLS's 0.021): 3 of them.
    assert float(m.group(1)) == pytest.approx(phi[0], abs=3 * 0.056)
    assert float(m.group(2)) == pytest.approx(phi[1], abs=3 * 0.042)
    assert np.load(out).shape == (2000, 3)  # t, gz, gz_kf


def _bad(capsys: pytest.CaptureFixture[str], args: list[str], log: Path, out: Path) -> str:
    """Run a refused command: exit 2, one ``error:`` line, nothing written, the log untouched."""
    before = log.read_bytes()
    files = sorted(log.parent.parent.rglob("*"))
    assert main(["denoise", str(log), *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    assert "Traceback" not in err
    assert sorted(log.parent.parent.rglob("*")) == files  # no output, no temporary file
    assert log.read_bytes() == before
    return lines[0]


def test_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f, _ = _log(tmp_path)
    out = tmp_path / "den.npy"
    assert "unknown filter" in _bad(capsys, ["--filter", "ukf"], f, out)
    assert "at least 1 particle" in _bad(capsys, ["--filter", "pf", "--particles", "0"], f, out)
    assert "'.txt'" in _bad(capsys, [], f, tmp_path / "den.txt")
    assert "is the input log" in _bad(capsys, [], f, f)
    wrong = tmp_path / "wrong.json"
    wrong.write_text(
        json.dumps({"A": [[0.9]], "H": [[1.0], [1.0]], "Q": [[1.0]], "R": [[1, 0], [0, 1]]})
    )
    msg = _bad(capsys, ["--model", str(wrong)], f, out)
    assert "H has shape (2, 1)" in msg
    wrong.write_text(json.dumps({"A": [[0.9, 0], [0, 0.5]], "H": [[1.0, 0]], "Q": [[1.0]]}))
    assert "A, H, Q, R" in _bad(capsys, ["--model", str(wrong)], f, out)
    wrong.write_text(json.dumps({"A": [[0.9, 0], [0, 0.5]], "H": [[1, 0]], "Q": [[1]], "R": [[1]]}))
    assert "Q has shape (1, 1)" in _bad(capsys, ["--model", str(wrong)], f, out)
    wrong.write_text(
        json.dumps({"channels": {"gx": {"state_space": StateSpace.ar([0.5], 1, 1).to_dict()}}})
    )
    assert "no model for channel gy" in _bad(capsys, ["--model", str(wrong)], f, out)
    assert "give ar1, auto" in _bad(capsys, ["--model", "ar2"], f, out)
    (tmp_path / "nan").mkdir()
    g, _ = _log(tmp_path / "nan", nan_at=17)
    msg = _bad(capsys, [], g, out)
    assert "sample 17" in msg
    assert "--fill interpolate" in msg
