"""StateSpace: validation and the AR companion form."""

from __future__ import annotations

import numpy as np
import pytest

from imunoise import InvalidParameterError, ShapeError
from imunoise.statespace import StateSpace


def test_ar2_companion_form_and_stationary_covariance() -> None:
    m = StateSpace.ar([0.5, -0.2], q=2.0, r=0.1)
    np.testing.assert_array_equal(m.A, [[0.5, -0.2], [1.0, 0.0]])
    np.testing.assert_array_equal(m.H, [[1.0, 0.0]])
    # P0 solves P = A P A' + Q (the stationary covariance).
    np.testing.assert_allclose(m.P0, m.A @ m.P0 @ m.A.T + m.Q, atol=1e-12)
    # AR(2) variance: (1 - phi2) q / ((1 + phi2)((1 - phi2)^2 - phi1^2)).
    p1, p2 = 0.5, -0.2
    gamma0 = (1 - p2) * 2.0 / ((1 + p2) * ((1 - p2) ** 2 - p1**2))
    assert m.P0[0, 0] == pytest.approx(gamma0, rel=1e-12)


def test_nonstationary_ar_gets_a_diffuse_start() -> None:
    m = StateSpace.ar([1.0], q=1.0, r=1.0)
    assert m.P0[0, 0] == pytest.approx(1e6)


@pytest.mark.parametrize(
    ("kwargs", "error", "pattern"),
    [
        ({"A": np.eye(2), "H": [[1.0]], "Q": np.eye(2), "R": [[1.0]]}, ShapeError, "H has shape"),
        (
            {"A": [[1.0]], "H": [[1.0]], "Q": [[-1.0]], "R": [[1.0]]},
            InvalidParameterError,
            "Q is not positive semi-definite",
        ),
        (
            {"A": np.eye(2), "H": [[1.0, 0.0]], "Q": [[1.0, 0.5], [0.0, 1.0]], "R": [[1.0]]},
            InvalidParameterError,
            "Q is not symmetric",
        ),
        (
            {"A": [[np.nan]], "H": [[1.0]], "Q": [[1.0]], "R": [[1.0]]},
            InvalidParameterError,
            "A has non-finite",
        ),
        (
            {"A": [[1.0]], "H": [[1.0]], "Q": [[1.0]], "R": [[1.0]], "x0": [0.0, 1.0]},
            ShapeError,
            "x0 has shape",
        ),
    ],
)
def test_invalid_models_are_refused(kwargs: dict[str, object], error: type, pattern: str) -> None:
    with pytest.raises(error, match=pattern):
        StateSpace(**kwargs)  # type: ignore[arg-type]


def test_frozen() -> None:
    m = StateSpace.ar([0.174], q=1.0, r=1.0)
    with pytest.raises(AttributeError):
        m.A = np.eye(1)  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        m.A[0, 0] = 2.0
    assert m.to_dict()["A"] == [[0.174]]
