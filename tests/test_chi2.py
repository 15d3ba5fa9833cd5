"""The core's chi-squared quantile (``imunoise_core::special``) against scipy.

``_core.chi2_ppf`` inverts the regularized incomplete gamma function
written in the core (series, continued fraction, Stirling's prefactor),
and ``_core.noise_quantiles`` gives the same quantiles for a bootstrap's
uniforms by walking each point's sorted uniforms. Checked here:

* against ``scipy.stats.chi2.ppf`` on a grid of 41 degrees of freedom from
  0.5 to 1e4 and 23 probabilities from 1e-12 to 1 - 1e-12: 1e-13 relative
  (the largest difference seen is 2.4e-14, at df 0.5 .. 1.3, where both
  carry the last digits of P);
* above df 1e4, where scipy's own quantile drifts (4.8e-12 at df 1e6,
  u 1e-6), against roots of P computed with mpmath at 50 digits
  (``mp.findroot`` on ``mp.gammainc``, 14 Dec 2026): 1e-14 relative;
* the exact law at two degrees of freedom, ``x = -2 ln(1 - u)``;
* the walk equals the element-by-element quantile to 4e-14, and the
  bootstrap's draws equal scipy's to 1e-13;
* the domain conventions of scipy (0, inf, NaN).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest
from scipy import stats

import imunoise
from imunoise import _core

_F = npt.NDArray[np.float64]

DFS = np.geomspace(0.5, 1e4, 41)
US = np.concatenate(
    [
        [1e-12, 1e-9, 1e-6, 1e-3],
        np.linspace(0.01, 0.99, 15),
        [1 - 1e-3, 1 - 1e-6, 1 - 1e-9, 1 - 1e-12],
    ]
)

# (df, u, x) with P(df/2, x/2) = u (or Q = 1 - u above 1/2) to 40 digits,
# by mpmath 1.3 at 50 digits; x rounded to 20 significant digits.
MPMATH = [
    (2e4, 1e-12, 18625.257939708452785),
    (2e4, 1e-06, 19063.670234379613068),
    (2e4, 0.158655, 19800.003126338845596),
    (2e4, 0.841345, 20199.996879422650458),
    (2e4, 0.999999, 20965.122329276512246),
    (1e6, 1e-12, 990084.03669372474076),
    (1e6, 1e-06, 993292.03373739129553),
    (1e6, 0.158655, 998585.78542634103494),
    (1e6, 0.841345, 1001414.2145765167083),
    (1e6, 0.999999, 1006736.7596362823007),
]


def grid() -> tuple[_F, _F]:
    u, df = np.meshgrid(US, DFS)
    return u.ravel(), df.ravel()


def test_quantile_equals_scipy_on_a_grid() -> None:
    u, df = grid()
    got = _core.chi2_ppf(u, df)
    np.testing.assert_allclose(got, stats.chi2.ppf(u, df), rtol=1e-13, atol=0.0)


@pytest.mark.parametrize(("df", "u", "x"), MPMATH)
def test_large_degrees_of_freedom_against_mpmath(df: float, u: float, x: float) -> None:
    got = float(_core.chi2_ppf(np.array([u]), np.array([df]))[0])
    assert got == pytest.approx(x, rel=1e-14)


def test_two_degrees_of_freedom_is_exponential() -> None:
    got = _core.chi2_ppf(US, np.full(US.shape, 2.0))
    np.testing.assert_allclose(got, -2.0 * np.log1p(-US), rtol=1e-14)


def test_domain_follows_scipy() -> None:
    u = np.array([0.0, 1.0, -0.1, 1.1, np.nan, 0.5, 0.5, 0.5, 0.5])
    df = np.array([3.0, 3.0, 3.0, 3.0, 3.0, 0.0, -1.0, np.nan, np.inf])
    got = _core.chi2_ppf(u, df)
    want = stats.chi2.ppf(u, df)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    np.testing.assert_array_equal(got[~np.isnan(want)], want[~np.isnan(want)])
    with pytest.raises(imunoise.ShapeError, match="df has 2 values for 3 probabilities"):
        _core.chi2_ppf(np.full(3, 0.5), np.ones(2))


def test_bootstrap_quantiles_walk_to_the_same_numbers() -> None:
    # Uniforms as identify draws them: one column per octave group.
    rng = np.random.default_rng(11)
    u = rng.random((300, 6))
    edf = np.geomspace(800.0, 0.6, 18)
    group = np.repeat(np.arange(6, dtype=np.int64), 3)
    got = _core.noise_quantiles(u, group, edf)
    assert got.shape == (300, 18)
    one = _core.chi2_ppf(u[:, group].ravel(), np.broadcast_to(edf, (300, 18)).ravel())
    np.testing.assert_allclose(got.ravel(), one, rtol=4e-14, atol=0.0)
    np.testing.assert_allclose(got, stats.chi2.ppf(u[:, group], edf), rtol=1e-13, atol=0.0)


def test_bootstrap_quantiles_name_bad_input() -> None:
    u = np.full((4, 2), 0.5)
    with pytest.raises(imunoise.InvalidParameterError, match=r"group\[1\] is 2"):
        _core.noise_quantiles(u, np.array([0, 2], dtype=np.int64), np.ones(2))
    with pytest.raises(imunoise.InvalidParameterError, match=r"group\[0\] is -1"):
        _core.noise_quantiles(u, np.array([-1, 0], dtype=np.int64), np.ones(2))
    u[2, 1] = 1.0
    with pytest.raises(imunoise.InvalidParameterError, match=r"uniform \[2, 1\] is 1"):
        _core.noise_quantiles(u, np.array([0, 1], dtype=np.int64), np.ones(2))
    with pytest.raises(imunoise.InvalidParameterError, match=r"edf\[1\] is 0"):
        _core.noise_quantiles(
            np.full((4, 2), 0.5), np.array([0, 1], dtype=np.int64), np.array([1.0, 0.0])
        )
