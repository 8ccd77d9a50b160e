"""Exact log marginal likelihood of repeated estimates and the factorisation behind it (docs/method.md, 'GP interpolation').

    log N(ȳ | μ1, K_uu + σ² diag(1/m)) − (N − n_u)/2·log(2πσ²) − ½ Σ log m_u − SS/(2σ²).

scikit-learn's ``GaussianProcessRegressor`` has neither the aggregation nor a
per-datum noise with a fitted scale, hence the hand-written likelihood and
gradient here; kernels and their gradients are scikit-learn's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, overload

import numpy as np
import scipy.linalg
from numpy.typing import NDArray
from sklearn.gaussian_process.kernels import Kernel

from gpff.gp._data import RepeatedMeasurements

_LOG_2PI = math.log(2.0 * math.pi)


@dataclass(frozen=True)
class _Factor:
    """Cholesky factor of Σ = K_uu + σ² diag(1/m), the prior mean used and α = Σ⁻¹(ȳ − μ)."""

    chol: NDArray[np.float64]  # (n_u, n_u), lower
    mean: float
    alpha: NDArray[np.float64]  # (n_u,)


def _factor(K: NDArray, counts: NDArray, ybar: NDArray, noise: float, prior_mean: float | None) -> _Factor:
    """Factor Σ; ``prior_mean=None`` uses the maximum-likelihood constant (GLS) mean."""
    S = K + np.diag(noise / counts)
    L = scipy.linalg.cholesky(S, lower=True, check_finite=False)
    if prior_mean is None:
        one = np.ones_like(ybar)
        s1 = scipy.linalg.cho_solve((L, True), one, check_finite=False)
        prior_mean = float(s1 @ ybar / (s1 @ one))
    alpha = scipy.linalg.cho_solve((L, True), ybar - prior_mean, check_finite=False)
    return _Factor(L, float(prior_mean), alpha)


@overload
def log_marginal_likelihood(
    kernel: Kernel,
    data: RepeatedMeasurements,
    noise_variance: float,
    prior_mean: float | None = ...,
    *,
    column: int = ...,
    eval_gradient: Literal[False] = ...,
) -> float: ...


@overload
def log_marginal_likelihood(
    kernel: Kernel,
    data: RepeatedMeasurements,
    noise_variance: float,
    prior_mean: float | None = ...,
    *,
    column: int = ...,
    eval_gradient: Literal[True],
) -> tuple[float, NDArray[np.float64]]: ...


@overload
def log_marginal_likelihood(
    kernel: Kernel,
    data: RepeatedMeasurements,
    noise_variance: float,
    prior_mean: float | None = ...,
    *,
    column: int = ...,
    eval_gradient: bool,
) -> float | tuple[float, NDArray[np.float64]]: ...


def log_marginal_likelihood(
    kernel: Kernel,
    data: RepeatedMeasurements,
    noise_variance: float,
    prior_mean: float | None = 0.0,
    *,
    column: int = 0,
    eval_gradient: bool = False,
) -> float | tuple[float, NDArray[np.float64]]:
    """Exact log marginal likelihood of repeated estimates from their sufficient statistics.

    Equals ``log N(y | μ1, B K_uu Bᵀ + σ² I)`` of the N raw estimates (B maps each
    estimate to its unique position) at the cost of an n_u × n_u factorisation.

    Parameters
    ----------
    kernel : Kernel
        Prior covariance of g (unit²), evaluated at ``data.positions``.
    data : RepeatedMeasurements
        Aggregated estimates.
    noise_variance : float
        σ², the variance of one estimate about g (unit²), > 0.
    prior_mean : float or None
        Constant prior mean μ (unit); ``None`` profiles it out at its maximum-
        likelihood value μ̂ = 1ᵀΣ⁻¹ȳ / 1ᵀΣ⁻¹1.
    column : int
        Which column of ``data.means`` / ``data.sum_squares``.
    eval_gradient : bool
        Also return the gradient.

    Returns
    -------
    lml : float
    gradient : ndarray, shape (kernel.n_dims + 1,), only with ``eval_gradient``
        d lml / d [kernel.theta, log σ²].  With ``prior_mean=None`` it is the
        gradient of the profiled likelihood (envelope theorem: ∂lml/∂μ = 0 at μ̂).

    Raises
    ------
    numpy.linalg.LinAlgError
        If Σ is not positive definite.
    """
    if eval_gradient:
        K, dK = kernel(data.positions, eval_gradient=True)
        return lml_of_matrices(K, dK, data, noise_variance, prior_mean, column)
    return lml_of_matrices(kernel(data.positions), None, data, noise_variance, prior_mean, column)


@overload
def lml_of_matrices(
    K: NDArray, dK: NDArray, data: RepeatedMeasurements, noise_variance: float, prior_mean: float | None, column: int
) -> tuple[float, NDArray[np.float64]]: ...


@overload
def lml_of_matrices(
    K: NDArray, dK: None, data: RepeatedMeasurements, noise_variance: float, prior_mean: float | None, column: int
) -> float: ...


def lml_of_matrices(
    K: NDArray,
    dK: NDArray | None,
    data: RepeatedMeasurements,
    noise_variance: float,
    prior_mean: float | None,
    column: int,
) -> float | tuple[float, NDArray[np.float64]]:
    """:func:`log_marginal_likelihood` from the kernel matrix K (n_u, n_u) at ``data.positions`` (unit²)
    and, for the gradient, its gradient dK (n_u, n_u, n_dims); dK None: the likelihood alone."""
    noise = float(noise_variance)
    ybar, m = data.means[:, column], data.counts.astype(float)
    n_u, n = data.n_unique, data.n_total
    ss = float(data.sum_squares[column])
    f = _factor(K, m, ybar, noise, prior_mean)
    lml = (
        -0.5 * float((ybar - f.mean) @ f.alpha)
        - float(np.sum(np.log(np.diag(f.chol))))
        - 0.5 * n_u * _LOG_2PI
        - 0.5 * (n - n_u) * (_LOG_2PI + math.log(noise))
        - 0.5 * float(np.sum(np.log(m)))
        - 0.5 * ss / noise
    )
    if dK is None:
        return lml
    S_inv = scipy.linalg.cho_solve((f.chol, True), np.eye(n_u), check_finite=False)
    W = np.outer(f.alpha, f.alpha) - S_inv  # ½ tr(W dΣ) is d log N(ȳ | μ, Σ)
    grad_kernel = 0.5 * np.einsum("ij,jik->k", W, dK)
    grad_noise = 0.5 * noise * float(np.sum(np.diag(W) / m)) - 0.5 * (n - n_u) + 0.5 * ss / noise
    return lml, np.append(grad_kernel, grad_noise)
