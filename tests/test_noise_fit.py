"""The Rust fit of the noise terms against a numpy/scipy reference.

``imunoise.identify(method="fit")`` runs its fits in the Rust core
(``imunoise_core::noise_fit``: Lawson-Hanson NNLS, the reweighted
maximum likelihood, BIC over the subsets, the bootstrap refits). The
reference below is the same method written on ``scipy.optimize.nnls`` (the
implementation identify had before the core took it over; it is also what
``benchmarks/identify.py`` times against). Both solve the same strictly
convex problems (the weighted bases have full column rank), so they must
agree to rounding: 1e-9 relative, on simulated Allan curves with known
terms, over every subset of the five terms (many of which put a term at
zero), for the selection, the bootstrap refits and the whole result. The
bootstrap's draws are scipy's ``chi2.ppf`` in the reference and the core's
quantile in ``_core.noise_bootstrap`` (equal to 1e-13: tests/test_chi2.py).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import numpy.typing as npt
import pytest
from scipy import optimize, stats

import imunoise
from imunoise import _core
from imunoise.noise import MODEL_ERROR, _basis

_F = npt.NDArray[np.float64]
RTOL = 1e-9


# --- the reference: numpy + scipy.optimize.nnls, same signatures as _core ---


def ref_wnnls(f: _F, avar: _F, edf: _F, start: _F | None = None, iterations: int = 40) -> _F:
    """IRLS-NNLS: weights sqrt(edf/2)/model, unit columns, stop at 1e-7."""
    root = np.sqrt(edf / 2.0)
    model = np.maximum(avar if start is None else start, 1e-300)
    c = np.zeros(f.shape[1])
    for _ in range(iterations):
        w = root / model
        a = f * w[:, None]
        scale = np.sqrt(np.einsum("ij,ij->j", a, a))
        scale[scale == 0] = 1.0
        sol, _ = optimize.nnls(a / scale, avar * w, maxiter=50 * f.shape[1])
        c = sol / scale
        new = np.maximum(f @ c, 1e-300)
        change = float(np.max(np.abs(new - model) / model))
        model = new
        if change < 1e-7:
            break
    return c


def ref_select(f: _F, avar: _F, edf: _F, infl: float) -> tuple[_F, npt.NDArray[np.bool_], float]:
    """Every subset fitted; the lowest BIC with edf/infl and log(n/infl) a term."""
    penalty = math.log(max(len(avar) / infl, 2.0))
    best: tuple[float, _F] | None = None
    for bits in range(1, 1 << f.shape[1]):
        mask = np.array([(bits >> j) & 1 == 1 for j in range(f.shape[1])])
        c = np.zeros(f.shape[1])
        c[mask] = ref_wnnls(f[:, mask], avar, edf)
        if np.any(c[mask] <= 0):
            continue
        m = np.maximum(f @ c, 1e-300)
        loglik = float(np.sum(-(edf / infl / 2.0) * (avar / m + np.log(m))))
        bic = -2.0 * loglik + mask.sum() * penalty
        if best is None or bic < best[0]:
            best = (bic, c)
    assert best is not None
    return best[1], best[1] > 0, best[0]


def ref_refit(f: _F, draws: _F, edf: _F, start: _F, iterations: int = 40) -> _F:
    """One reference fit per row of draws."""
    return np.array([ref_wnnls(f, d, edf, start, iterations) for d in draws])


def ref_bootstrap(  # noqa: PLR0917 (the signature of _core.noise_bootstrap)
    f: _F, model: _F, edf: _F, group: npt.NDArray[np.int64], u: _F, iterations: int = 40
) -> _F:
    """scipy's chi-squared quantiles of the group uniforms, then ref_refit."""
    draws = model * stats.chi2.ppf(u[:, group], edf) / edf
    return ref_refit(f, draws, edf, model, iterations)


# --- simulated curves with known terms ---

# (name, simulate keyword arguments): white noise alone, the three-term
# gyro, quantization + white + ramp, and a heavy random walk.
CASES = [
    ("N", {"arw": 1e-4}),
    ("NBK", {"arw": 1e-4, "bias_instability": 2e-5, "rrw": 2e-6}),
    ("QNR", {"quantization": 2e-5, "arw": 5e-5, "rate_ramp": 1e-6}),
    ("NK", {"arw": 3e-3, "rrw": 1e-4}),
]


def curve(kwargs: dict[str, float], seed: int) -> imunoise.AllanResult:
    return imunoise.allan(imunoise.simulate(3600.0, 100.0, seed=seed, **kwargs), 100.0)


def problem(r: imunoise.AllanResult) -> tuple[_F, _F, _F, float]:
    """Basis, curve, EDF (with the model floor) and overlap, as identify builds them."""
    tau = np.asarray(r.tau, dtype=np.float64)
    edf = 1.0 / (1.0 / np.maximum(np.asarray(r.edf), 1.0) + MODEL_ERROR**2 / 2.0)
    infl = max(len(tau) / max(math.log2(tau[-1] / tau[0]), 1.0), 1.0)
    return _basis(tau), np.asarray(r.avar, dtype=np.float64), edf, infl


@pytest.fixture(scope="module", params=[(n, k, s) for n, k in CASES for s in (1, 2)], ids=str)
def prob(request: pytest.FixtureRequest) -> tuple[_F, _F, _F, float]:
    _, kwargs, seed = request.param
    return problem(curve(kwargs, seed))


def subsets() -> Iterator[npt.NDArray[np.bool_]]:
    for bits in range(1, 32):
        yield np.array([(bits >> j) & 1 == 1 for j in range(5)])


def assert_same(got: _F, want: _F) -> None:
    """Equal to RTOL of the largest coefficient; zeros exactly zero."""
    np.testing.assert_array_equal(got > 0, want > 0)
    np.testing.assert_allclose(got, want, rtol=RTOL, atol=RTOL * float(np.max(np.abs(want))))


def test_every_subset_fit_equals_the_reference(prob: tuple[_F, _F, _F, float]) -> None:
    f, avar, edf, _ = prob
    zeros = 0
    for mask in subsets():
        fm = np.ascontiguousarray(f[:, mask])
        want = ref_wnnls(fm, avar, edf)
        assert_same(_core.noise_wnnls(fm, avar, edf), want)
        zeros += int(np.sum(want == 0))
    # Most subsets carry a term the curve does not have: it goes to zero.
    assert zeros >= 10


def test_selection_equals_the_reference(prob: tuple[_F, _F, _F, float]) -> None:
    f, avar, edf, infl = prob
    coef, used, bic = _core.noise_select(f, avar, edf, infl)
    r_coef, r_used, r_bic = ref_select(f, avar, edf, infl)
    np.testing.assert_array_equal(used, r_used)
    assert_same(coef, r_coef)
    assert bic == pytest.approx(r_bic, rel=RTOL)


def test_bootstrap_refits_equal_the_reference(prob: tuple[_F, _F, _F, float]) -> None:
    f, avar, edf, infl = prob
    coef, used, _ = _core.noise_select(f, avar, edf, infl)
    fu = np.ascontiguousarray(f[:, used])
    model = f @ coef
    # Curves drawn from each point's chi-squared law around the model.
    rng = np.random.default_rng(3)
    draws = model * rng.chisquare(edf, size=(20, len(edf))) / edf
    got = _core.noise_refit(fu, draws, edf, model)
    want = ref_refit(fu, draws, edf, model)
    for g, w in zip(got, want, strict=True):
        assert_same(g, w)


def test_parametric_bootstrap_equals_the_reference(prob: tuple[_F, _F, _F, float]) -> None:
    f, avar, edf, infl = prob
    coef, used, _ = _core.noise_select(f, avar, edf, infl)
    fu = np.ascontiguousarray(f[:, used])
    model = f @ coef
    group = np.repeat(np.arange(len(edf) // 3 + 1, dtype=np.int64), 3)[: len(edf)]
    u = np.random.default_rng(4).random((20, int(group.max()) + 1))
    got = _core.noise_bootstrap(fu, model, edf, group, u)
    want = ref_bootstrap(fu, model, edf, group, u)
    for g, w in zip(got, want, strict=True):
        assert_same(g, w)


@pytest.mark.parametrize(("name", "kwargs"), CASES, ids=[c[0] for c in CASES])
def test_identify_equals_the_reference_path(
    name: str, kwargs: dict[str, float], monkeypatch: pytest.MonkeyPatch
) -> None:
    r = curve(kwargs, 5)
    rust = imunoise.identify(r, bootstrap=40).to_dict()
    monkeypatch.setattr(_core, "noise_select", ref_select)
    monkeypatch.setattr(_core, "noise_bootstrap", ref_bootstrap)
    ref = imunoise.identify(r, bootstrap=40).to_dict()
    present = 0
    for sym, t in ref["terms"].items():
        got = rust["terms"][sym]
        assert (got["value"] is None) == (t["value"] is None), (name, sym)
        if t["value"] is not None:
            present += 1
            assert got["value"] == pytest.approx(t["value"], rel=RTOL)
            assert got["ci"] == pytest.approx(t["ci"], rel=RTOL)
    assert present >= len(name) - 1, (name, ref["terms"])


def test_bad_input_names_the_array() -> None:
    f = _basis(np.array([1.0, 2.0, 4.0]))
    with pytest.raises(imunoise.ShapeError, match="edf has 2 values for 3 points"):
        _core.noise_wnnls(f, np.ones(3), np.ones(2))
    with pytest.raises(imunoise.InvalidParameterError, match=r"avar\[1\] is NaN"):
        _core.noise_select(f, np.array([1.0, np.nan, 1.0]), np.ones(3), 1.0)
    with pytest.raises(imunoise.InvalidParameterError, match="zero at every tau"):
        _core.noise_select(f, np.zeros(3), np.ones(3), 1.0)
