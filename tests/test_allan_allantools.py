"""imunoise.allan against allantools 2024.6 on random data.

Where the definitions agree, the deviations must match to 1e-10 relative
and the term counts exactly; the tau grids must be the same.
"""

from __future__ import annotations

import allantools
import numpy as np
import pytest

import imunoise

PEERS = {
    "standard": allantools.adev,
    "overlapping": allantools.oadev,
    "modified": allantools.mdev,
    "time": allantools.tdev,
    "hadamard": allantools.hdev,
    "overlapping_hadamard": allantools.ohdev,
    "total": allantools.totdev,
}


@pytest.fixture(scope="module")
def gyro() -> np.ndarray:
    # White rate + random walk + a large offset, 50 000 samples at 200 Hz.
    rng = np.random.default_rng(7)
    return 300.0 + rng.standard_normal(50_000) + np.cumsum(1e-3 * rng.standard_normal(50_000))


@pytest.mark.parametrize("kind", list(PEERS))
@pytest.mark.parametrize("grid", ["octave", "decade"])
def test_rate_input_matches(gyro: np.ndarray, kind: str, grid: str) -> None:
    rate = 200.0
    t, d, _, n = PEERS[kind](gyro, rate=rate, data_type="freq", taus=grid)
    r = imunoise.allan(gyro, rate, kind=kind, taus=grid, ci=None)
    if kind == "total":
        # imunoise stops the total deviation at tau = T/2 (SP 1065, as
        # Stable32); allantools goes on to T.
        keep = t <= r.tau[-1] * (1 + 1e-12)
        t, d, n = t[keep], d[keep], n[keep]
    np.testing.assert_allclose(r.tau, t, rtol=1e-15)
    np.testing.assert_allclose(r.adev, d, rtol=1e-10)
    np.testing.assert_array_equal(r.n, n)


@pytest.mark.parametrize("kind", list(PEERS))
def test_angle_input_matches(gyro: np.ndarray, kind: str) -> None:
    rate = 200.0
    x = np.cumsum(gyro - gyro.mean()) / rate
    t, d, _, n = PEERS[kind](x, rate=rate, data_type="phase", taus=[0.005, 0.05, 1.0, 20.0])
    r = imunoise.allan(x, rate, kind=kind, taus=[0.005, 0.05, 1.0, 20.0], input="angle", ci=None)
    np.testing.assert_allclose(r.tau, t, rtol=1e-15)
    np.testing.assert_allclose(r.adev, d, rtol=1e-9)
    np.testing.assert_array_equal(r.n, n)


def test_confidence_interval_matches_allantools(gyro: np.ndarray) -> None:
    # allantools' Greenhall EDF and chi-squared interval at a given alpha.
    r = imunoise.allan(gyro, 200.0, taus="octave", noise=0, ci=0.683)
    n_phase = gyro.size + 1
    for i in range(len(r)):
        edf = allantools.edf_greenhall(
            alpha=0, d=2, m=int(r.m[i]), N=n_phase, overlapping=True, modified=False
        )
        lo, hi = allantools.confidence_interval(r.adev[i], edf=edf, ci=0.683)
        assert r.edf[i] == pytest.approx(edf, rel=1e-9)
        assert r.ci_low[i] == pytest.approx(lo, rel=1e-9)
        assert r.ci_high[i] == pytest.approx(hi, rel=1e-9)


@pytest.mark.parametrize(
    ("kind", "d", "overlapping", "modified"),
    [
        ("standard", 2, False, False),
        ("modified", 2, True, True),
        ("hadamard", 3, False, False),
        ("overlapping_hadamard", 3, True, False),
    ],
)
@pytest.mark.parametrize("alpha", [2, 1, 0, -1, -2])
def test_edf_matches_allantools_for_every_noise(  # noqa: PLR0917 (pytest parameters)
    gyro: np.ndarray, kind: str, d: int, overlapping: bool, modified: bool, alpha: int
) -> None:
    r = imunoise.allan(gyro, 200.0, kind=kind, taus="octave", noise=alpha)
    for i in range(len(r)):
        m = int(r.m[i])
        try:
            want = allantools.edf_greenhall(
                alpha=alpha,
                d=d,
                m=m,
                N=gyro.size + 1,
                overlapping=overlapping,
                modified=modified,
            )
        except NotImplementedError:  # allantools' open case (alpha=2, few terms)
            continue
        assert r.edf[i] == pytest.approx(want, rel=1e-9), (kind, alpha, m)


def test_noise_identification_matches_allantools(gyro: np.ndarray) -> None:
    r = imunoise.allan(gyro, 200.0, taus="octave")
    for m, a in zip(r.m, r.alpha, strict=True):
        if gyro.size // m < 30:
            continue
        want = allantools.autocorr_noise_id(gyro, int(m), data_type="freq")[0]
        assert a == max(want, -2), m
