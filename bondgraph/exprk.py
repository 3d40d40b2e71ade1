"""Coefficients of the exponential fourth-order Runge-Kutta step (``Method.EXP_RK4``).

A model ``x' = f(x, u)`` is split as ``f(x, u) = A x + N(x, u)`` with a constant matrix ``A``
(a Jacobian of ``f`` at a chosen operating point). Cox and Matthews' ETDRK4 [1]_ integrates
the linear part exactly, through the matrix functions ``phi_k(h A)``, and the remainder ``N``
with the four stages of classical RK4 (at ``0, h/2, h/2, h``):

* an electrical pole ``L/R`` far below the step (the stiff part of a motor drive) no longer
  limits the step: it is in ``exp(h A)``;
* a linear model with a constant input is integrated exactly (to rounding), whatever ``h``;
* with ``A = 0`` the step is the classical RK4 step.

Written in terms of ``f`` itself (``N = f - A x``, every matrix a function of ``A``, so they
commute), the step is an explicit Runge-Kutta step with matrix weights,

``s_1 = x``, ``s_i = x + sum_{j<i} W_ij f(s_j)``, ``x_next = x + sum_j B_j f(s_j)``,

with ten ``n x n`` matrices computed once per ``(A, h)`` (:func:`exp_rk4_weights`); a step costs
four evaluations of ``f`` and ten matrix-vector products. :class:`~bondgraph.stepper.Stepper`
and the compiled :class:`~bondgraph.codegen.calls.CTicker` use the same weights, so the two
agree to rounding.

References
----------
.. [1] S. M. Cox and P. C. Matthews, "Exponential time differencing for stiff systems",
   J. Comput. Phys. 176 (2002) 430-455.

Examples
--------
The weights of ``A = 0`` are those of RK4 (``h/6, h/3, h/3, h/6``):

>>> import numpy as np
>>> w = exp_rk4_weights(np.zeros((1, 1)), 0.6)
>>> [round(float(b[0, 0]), 12) for b in w.b]
[0.1, 0.2, 0.2, 0.1]
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from .errors import SimulationError

if TYPE_CHECKING:  # pragma: no cover
    from .odesystem import ODESystem

__all__ = ["ExpRK4Weights", "exp_rk4_weights", "phi_functions", "linear_part",
           "EXP_MAX_STATES"]

#: Largest system the exponential step is offered for: its weights are ten dense ``n x n``
#: matrices (for larger models use RK4 or the implicit methods).
EXP_MAX_STATES = 64


def phi_functions(M: np.ndarray, kmax: int = 3) -> list[np.ndarray]:
    """``[phi_0(M), ..., phi_kmax(M)]``, ``phi_0 = exp``, ``phi_k(z) = sum_j z^j / (j + k)!``.

    Computed from one exponential of the block matrix ``[[M, I, 0..], [0, 0, I, ..], ..]``
    (its first block row holds ``exp(M), phi_1(M), ..., phi_kmax(M)``), which is accurate also
    where ``M`` is nearly singular (no division by ``M``).

    Examples
    --------
    >>> import numpy as np
    >>> p = phi_functions(np.array([[-2.0]]))
    >>> bool(abs(p[1][0, 0] - (1 - np.exp(-2.0)) / 2.0) < 1e-15)
    True
    """
    n = M.shape[0]
    big = np.zeros((n * (kmax + 1), n * (kmax + 1)))
    big[:n, :n] = M
    for k in range(kmax):
        big[n * k:n * (k + 1), n * (k + 1):n * (k + 2)] = np.eye(n)
    E = _expm(big)
    return [E[:n, :n]] + [E[:n, n * k:n * (k + 1)] for k in range(1, kmax + 1)]


def _expm(M: np.ndarray) -> np.ndarray:
    """``exp(M)`` by scaling and squaring with a Taylor polynomial: for the small matrices here
    about 50x faster than ``scipy.linalg.expm`` (which costs milliseconds per call in its
    checks), to about 1e-15 of ``|exp(M)|``."""
    norm = float(np.max(np.sum(np.abs(M), axis=1))) if M.size else 0.0
    s = max(0, int(np.ceil(np.log2(norm / 0.25)))) if norm > 0.25 else 0
    X = M / (2.0 ** s)
    term = np.eye(M.shape[0])
    E = term.copy()
    for j in range(1, 19):            # |X| <= 1/4: the 18th term is below 1e-24 of |E|
        term = term @ X / j
        E += term
    for _ in range(s):
        E = E @ E
    return E


@dataclass(frozen=True)
class ExpRK4Weights:
    """The matrix weights of one exponential RK4 step of length ``h`` [s].

    Attributes
    ----------
    h : float
        Step [s].
    A : ndarray, shape (n, n)
        The linear part [1/s].
    w : tuple of ndarray
        ``W21, W31, W32, W41, W42, W43`` [s]: stage ``i`` is ``x + sum_j W_ij f(s_j)``.
    b : tuple of ndarray
        ``B1 .. B4`` [s]: ``x_next = x + sum_j B_j f(s_j)``.
    """

    h: float
    A: np.ndarray
    w: tuple[np.ndarray, ...]
    b: tuple[np.ndarray, ...]

    def flat(self) -> list[float]:
        """The ten matrices row-major, ``W21, W31, W32, W41, W42, W43, B1, B2, B3, B4``."""
        return [float(v) for m in (*self.w, *self.b) for v in m.reshape(-1)]


def exp_rk4_weights(A: Any, h: float) -> ExpRK4Weights:
    """The weights of Cox and Matthews' ETDRK4 step of length ``h`` [s] about ``A`` [1/s].

    Parameters
    ----------
    A : array_like, shape (n, n)
        Constant linear part of the rhs (finite) [1/s].
    h : float
        Step [s] (``dt / substeps``).

    Returns
    -------
    ExpRK4Weights

    Examples
    --------
    One step of ``x' = -k x + k`` (a first-order lag to 1) is exact for any step:

    >>> import numpy as np
    >>> k, h = 50.0, 0.1
    >>> w = exp_rk4_weights(np.array([[-k]]), h)
    >>> f = lambda x: -k * x + k
    >>> s2 = 0.0 + w.w[0][0, 0] * f(0.0)
    >>> s3 = 0.0 + w.w[1][0, 0] * f(0.0) + w.w[2][0, 0] * f(s2)
    >>> s4 = 0.0 + w.w[3][0, 0] * f(0.0) + w.w[4][0, 0] * f(s2) + w.w[5][0, 0] * f(s3)
    >>> x1 = sum(b[0, 0] * f(s) for b, s in zip(w.b, (0.0, s2, s3, s4)))
    >>> bool(abs(x1 - (1 - np.exp(-k * h))) < 1e-12)
    True
    """
    A = np.array(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise SimulationError(f"exponential RK4: the linear part must be a square matrix, got "
                              f"shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise SimulationError("exponential RK4: the linear part contains NaN or inf; give the "
                              "Jacobian at a finite operating point")
    if not (h > 0 and np.isfinite(h)):
        raise SimulationError(f"exponential RK4: the step must be positive, got {h} s")
    return _weights(A.tobytes(), A.shape[0], float(h))


@functools.lru_cache(maxsize=64)
def _weights(key: bytes, n: int, h: float) -> ExpRK4Weights:
    """The weights of the ``n x n`` matrix whose bytes are ``key`` (cached: a closed-loop run
    builds its plant stepper once per run and parameter epoch, with the same ``A`` and ``h``)."""
    A = np.frombuffer(key, dtype=float).reshape(n, n).copy()
    A.setflags(write=False)
    P = phi_functions(h * A)
    H = phi_functions(0.5 * h * A, kmax=1)
    Q = 0.5 * h * H[1]
    B1 = h * (P[1] - 3.0 * P[2] + 4.0 * P[3])
    B2 = h * (2.0 * P[2] - 4.0 * P[3])
    B4 = h * (4.0 * P[3] - P[2])
    QAQ = Q @ A @ Q
    W41, W42, W43 = QAQ + 2.0 * QAQ @ A @ Q, -2.0 * QAQ, 2.0 * Q
    b1 = B1 - B2 @ A @ Q + B2 @ A @ QAQ - B4 @ A @ W41
    b2 = B2 - B2 @ A @ Q - B4 @ A @ W42
    b3 = B2 - B4 @ A @ W43
    mats = (Q, -QAQ, Q.copy(), W41, W42, W43, b1, b2, b3, B4)
    for m in mats:
        m.setflags(write=False)        # shared by every caller of the cache
    return ExpRK4Weights(h, A, mats[:6], mats[6:])


def linear_part(system: "ODESystem", linear: Any,
                jacobian: Callable[[np.ndarray, np.ndarray], Any]) -> np.ndarray:
    """The ``A`` of ``Method.EXP_RK4`` for ``system``: ``linear`` checked, or (``None``)
    ``jacobian(x0, 0)``, the Jacobian at the initial state with zero inputs [1/s].

    Examples
    --------
    >>> from bondgraph.library import rc_circuit
    >>> from bondgraph import BoundModel
    >>> rc = rc_circuit(R=1e3, C=1e-6).compile()
    >>> linear_part(rc, None, BoundModel(rc).jacobian).tolist()     # -1 / (R C)
    [[-1000.0]]
    """
    n = system.n_states
    if n > EXP_MAX_STATES:
        raise SimulationError(f"system {system.name!r}: Method.EXP_RK4 is for systems of up to "
                              f"{EXP_MAX_STATES} states (dense weights), this one has {n}; use "
                              "Method.RK4 or an implicit method")
    if linear is None:
        A = np.asarray(jacobian(np.asarray(system.x0, float), np.zeros(len(system.inputs))),
                       dtype=float)
    else:
        A = np.array(linear, dtype=float)
    if A.shape != (n, n):
        raise SimulationError(f"system {system.name!r}: the linear part of Method.EXP_RK4 must "
                              f"be {n} x {n} (one row and column per state), got shape "
                              f"{A.shape}")
    if not np.all(np.isfinite(A)):
        raise SimulationError(f"system {system.name!r}: the linear part of Method.EXP_RK4 "
                              "contains NaN or inf; give a Jacobian at a finite operating point")
    return A
