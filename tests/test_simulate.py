"""imunoise.simulate: each term has the Allan signature IEEE Std 952 gives it.

Tolerances come from the Greenhall intervals of the overlapping ADEV
(VECTORS.md section 8) at the lengths used, taken at 3-4 sigma or more.
"""

from __future__ import annotations

import numpy as np
import pytest

import imunoise
from imunoise import InvalidParameterError
from imunoise.noise import FLOOR


def test_same_seed_same_numbers_and_independent_channels() -> None:
    a = imunoise.simulate(100.0, 50.0, arw=0.01, rrw=1e-4, seed=42, channels=3)
    b = imunoise.simulate(100.0, 50.0, arw=0.01, rrw=1e-4, seed=42, channels=3)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (5000, 3)
    corr = np.corrcoef(a.T)
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 0.1)


def test_white_noise_level() -> None:
    n_arw = 0.002
    r = imunoise.allan(
        imunoise.simulate(2000.0, 100.0, arw=n_arw, seed=1), 100.0, taus=[0.01, 1.0, 10.0]
    )
    # N = ADEV(tau) sqrt(tau); 1-sigma at m = 1000 on 2e5 samples is ~4 %.
    np.testing.assert_allclose(r.adev * np.sqrt(r.tau), n_arw, rtol=0.12)


def test_flicker_floor_is_0_6643_b() -> None:
    b = 1e-3
    ratios = []
    for seed in range(3):
        y = imunoise.simulate(20000.0, 100.0, bias_instability=b, seed=seed)
        r = imunoise.allan(y, 100.0, taus=[0.1, 1.0, 10.0, 100.0])
        ratios.append(r.adev / (FLOOR * b))
    mean = np.mean(ratios, axis=0)
    # The floor holds on the band: within 5 % from 0.1 s to 100 s.
    np.testing.assert_allclose(mean, 1.0, atol=0.05)


def test_random_walk_level() -> None:
    k = 1e-4
    r = imunoise.allan(imunoise.simulate(20000.0, 10.0, rrw=k, seed=2), 10.0, taus=[10.0, 100.0])
    np.testing.assert_allclose(r.adev / np.sqrt(r.tau / 3.0), k, rtol=0.25)


def test_quantization_is_exact_in_expectation() -> None:
    # White angle noise of std Q: E[AVAR(tau)] = 3 Q^2 / tau^2 for every m.
    q = 1e-4
    y = imunoise.simulate(1000.0, 100.0, quantization=q, seed=3)
    r = imunoise.allan(y, 100.0, taus=[0.01, 0.1, 1.0])
    np.testing.assert_allclose(r.avar, 3 * q**2 / r.tau**2, rtol=0.05)


def test_rate_ramp_is_exact() -> None:
    y = imunoise.simulate(1000.0, 10.0, rate_ramp=1e-3, seed=0)
    r = imunoise.allan(y, 10.0, taus=[1.0, 10.0, 100.0], ci=None)
    np.testing.assert_allclose(r.adev, 1e-3 * r.tau / np.sqrt(2), rtol=1e-9)


def test_ar1_and_gauss_markov() -> None:
    y = imunoise.simulate(1800.0, 100.0, ar=([0.174], 1.0), seed=5)
    yc = y - y.mean()
    r1 = float(yc[:-1] @ yc[1:] / (yc @ yc))
    assert r1 == pytest.approx(0.174, abs=0.01)  # sd 1/sqrt(n) = 0.0024
    g = imunoise.simulate(5000.0, 10.0, gauss_markov=(0.3, 2.0), seed=6)
    assert g.std() == pytest.approx(0.3, rel=0.08)


def test_study_gyro_matches_table_one_raw_row() -> None:
    y = imunoise.study_gyro(seed=0)
    assert y.shape == (180_000,)
    m = imunoise.identify(imunoise.allan(np.deg2rad(y), 100.0))
    assert m.terms["N"].value == pytest.approx(1.426, rel=0.03)  # deg/sqrt(h)
    assert m.terms["B"].value == pytest.approx(16.726, rel=0.25)  # deg/h


@pytest.mark.parametrize(
    "kwargs",
    [
        {"arw": -1.0},
        {"gauss_markov": (1.0, 0.0)},
        {"channels": 0},
        {"seed": -3},
        {"flicker_band": (10.0, 1.0), "bias_instability": 1.0},
    ],
)
def test_bad_specs(kwargs: dict[str, object]) -> None:
    with pytest.raises(InvalidParameterError):
        imunoise.simulate(10.0, 100.0, **kwargs)  # type: ignore[arg-type]
