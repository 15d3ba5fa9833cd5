r"""Linear Gaussian state-space models, the common currency of models and filters.

.. math::

    X_k = A X_{k-1} + w_k,\quad w_k \sim \mathcal N(0, Q) \qquad
    Z_k = H X_k + v_k,\quad v_k \sim \mathcal N(0, R)

with :math:`X_0 \sim \mathcal N(x_0, P_0)`. The study (Hu 2019) uses the
scalar AR(1) case, ``A = 0.174``, ``H = 1``. An AR(p) state
:math:`x_k = \phi_1 x_{k-1} + \dots + \phi_p x_{k-p} + w_k` is put in
companion form: the state is :math:`(x_k, x_{k-1}, \dots, x_{k-p+1})`, ``A``
has the coefficients in its first row and ones below the diagonal, only the
first state is driven (``Q[0, 0] = q``) and observed (``H = [1, 0, ...]``).

>>> from imunoise.statespace import StateSpace
>>> m = StateSpace.ar([0.174], q=1.0, r=0.5)
>>> m.A, m.H, m.n_states
(array([[0.174]]), array([[1.]]), 1)
>>> round(float(m.P0[0, 0]), 4)          # stationary variance q / (1 - phi^2)
1.0312
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from imunoise.errors import InvalidParameterError, ShapeError

__all__ = ["StateSpace"]

Matrix = npt.NDArray[np.float64]


def _matrix(name: str, value: npt.ArrayLike, shape: tuple[int, int]) -> Matrix:
    a = np.atleast_2d(np.asarray(value, dtype=np.float64))
    if a.shape != shape:
        raise ShapeError(f"{name} has shape {a.shape}; the model needs {shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidParameterError(f"{name} has non-finite entries: {a.tolist()}")
    a.setflags(write=False)
    return a


def _covariance(name: str, value: npt.ArrayLike, size: int) -> Matrix:
    a = _matrix(name, value, (size, size))
    if not np.allclose(a, a.T, rtol=1e-10, atol=1e-14 * max(1.0, float(np.abs(a).max()))):
        raise InvalidParameterError(f"{name} is not symmetric: {a.tolist()}")
    low = float(np.linalg.eigvalsh(a).min())
    if low < -1e-12 * max(1.0, float(np.abs(a).max())):
        raise InvalidParameterError(
            f"{name} is not positive semi-definite (smallest eigenvalue {low:.3g}); "
            "a covariance must have non-negative eigenvalues"
        )
    return a


@dataclass(frozen=True, init=False)
class StateSpace:
    """A linear Gaussian state-space model (validated, read-only).

    Attributes
    ----------
    A : (k, k) float
        State transition.
    H : (p, k) float
        Measurement matrix.
    Q : (k, k) float
        Process-noise covariance (symmetric, positive semi-definite).
    R : (p, p) float
        Measurement-noise covariance (symmetric, positive semi-definite).
    x0 : (k,) float
        Mean of the initial state.
    P0 : (k, k) float
        Covariance of the initial state.

    """

    A: Matrix
    H: Matrix
    Q: Matrix
    R: Matrix
    x0: npt.NDArray[np.float64]
    P0: Matrix

    def __init__(  # noqa: PLR0917 (the six matrices of the textbook, in their order)
        self,
        A: npt.ArrayLike,
        H: npt.ArrayLike,
        Q: npt.ArrayLike,
        R: npt.ArrayLike,
        x0: npt.ArrayLike | None = None,
        P0: npt.ArrayLike | None = None,
    ) -> None:
        """Validate and freeze the matrices (``x0`` defaults to 0, ``P0`` to Q)."""
        a = np.atleast_2d(np.asarray(A, dtype=np.float64))
        k = a.shape[0]
        h = np.atleast_2d(np.asarray(H, dtype=np.float64))
        p = h.shape[0]
        object.__setattr__(self, "A", _matrix("A", a, (k, k)))
        object.__setattr__(self, "H", _matrix("H", h, (p, k)))
        object.__setattr__(self, "Q", _covariance("Q", Q, k))
        object.__setattr__(self, "R", _covariance("R", R, p))
        x = np.zeros(k) if x0 is None else np.atleast_1d(np.asarray(x0, dtype=np.float64))
        if x.shape != (k,):
            raise ShapeError(f"x0 has shape {x.shape}; the model needs ({k},)")
        x.setflags(write=False)
        object.__setattr__(self, "x0", x)
        object.__setattr__(self, "P0", _covariance("P0", self.Q if P0 is None else P0, k))

    @property
    def n_states(self) -> int:
        """Number of states ``k``."""
        return int(self.A.shape[0])

    @property
    def n_obs(self) -> int:
        """Number of measurements per step ``p``."""
        return int(self.H.shape[0])

    @classmethod
    def ar(
        cls,
        phi: npt.ArrayLike,
        q: float,
        r: float,
        *,
        x0: npt.ArrayLike | None = None,
        P0: npt.ArrayLike | None = None,
    ) -> StateSpace:
        """AR(p) state observed in white noise, in companion form.

        Parameters
        ----------
        phi : (p,) array_like
            AR coefficients ``phi_1 .. phi_p``.
        q : float
            Variance of the AR driving noise ``w``.
        r : float
            Variance of the measurement noise ``v``.
        x0, P0 : optional
            Initial mean (default 0) and covariance (default: the stationary
            covariance when the AR process is stationary, else ``q`` times
            the identity times 1e6, a diffuse start).

        """
        c = np.atleast_1d(np.asarray(phi, dtype=np.float64))
        if c.ndim != 1 or c.size == 0:
            raise ShapeError("phi must be a non-empty 1-D sequence of AR coefficients")
        if q < 0 or r < 0:
            raise InvalidParameterError(f"noise variances must be >= 0 (q={q}, r={r})")
        k = c.size
        a = np.zeros((k, k))
        a[0, :] = c
        a[1:, :-1] = np.eye(k - 1)
        qm = np.zeros((k, k))
        qm[0, 0] = q
        h = np.zeros((1, k))
        h[0, 0] = 1.0
        if P0 is None:
            if np.max(np.abs(np.linalg.eigvals(a))) < 1.0:
                # scipy.linalg loads here, not with the package (a quarter second).
                from scipy import linalg  # noqa: PLC0415

                p0: Any = linalg.solve_discrete_lyapunov(a, qm)
                p0 = (p0 + p0.T) / 2.0
            else:
                p0 = np.eye(k) * max(q, 1e-300) * 1e6
        else:
            p0 = P0
        return cls(a, h, qm, [[r]], x0, p0)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested lists (JSON-ready)."""
        return {
            "A": self.A.tolist(),
            "H": self.H.tolist(),
            "Q": self.Q.tolist(),
            "R": self.R.tolist(),
            "x0": self.x0.tolist(),
            "P0": self.P0.tolist(),
        }
