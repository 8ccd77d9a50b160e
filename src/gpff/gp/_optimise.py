"""Maximum-likelihood hyperparameters of one parameter GP (L-BFGS-B in log space, seeded restarts)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.optimize
from numpy.typing import NDArray
from sklearn.base import clone
from sklearn.gaussian_process.kernels import Kernel
from threadpoolctl import threadpool_limits

from gpff.gp._data import RepeatedMeasurements
from gpff.gp._likelihood import lml_of_matrices
from gpff.gp._prepared import prepare


def optimise_hyperparameters(
    kernel: Kernel,
    noise: float,
    noise_lohi: tuple[float, float] | None,
    data: RepeatedMeasurements,
    col: int,
    prior_mean: float | None,
    rng: np.random.Generator,
    n_restarts: int,
    warm_start: NDArray[np.float64] | None = None,
    refine: bool = True,
) -> tuple[Kernel, float, NDArray[np.float64]]:
    """Maximise the exact LML over x = [kernel.theta, log σ²] (log space) with seeded restarts.

    Cold (``warm_start=None``): L-BFGS-B from the initial hyperparameters and from ``n_restarts``
    points drawn uniformly in the log bounds by ``rng``. Warm: from each row of ``warm_start``
    (n_starts, n_x), clipped into the bounds, instead (no point is drawn), e.g. the optima of a
    previous fit's starts on data that changed little: each start then continues its own basin
    of attraction and converges in a few iterations (a basin that no start tracks is not found,
    which a cold search might). Either way the result is the best optimum found, judged on the
    LML of ``data``. ``refine=False`` (warm only) runs no search: the best of
    the warm starts, as they are (e.g. a search's own optima on the same data: its result, bit for bit).

    Returns
    -------
    kernel : Kernel
        A clone of ``kernel`` at the best optimum.
    noise : float
        σ² at it (unit²; ``noise`` itself when not free).
    optima : ndarray, shape (n_starts, n_x)
        The optimum each start converged to, in start order (failed starts: their start), the
        ``warm_start`` of a later fit. n_x = kernel.n_dims (+ 1 with a free noise variance).
    """
    p = kernel.n_dims
    free_noise = noise_lohi is not None
    bounds = kernel.bounds.reshape(-1, 2)
    if noise_lohi is not None:
        with np.errstate(divide="ignore"):  # a bound of 0 (underflow) is refused below, by name
            bounds = np.vstack([bounds, np.log(noise_lohi)])
    if bounds.shape[0] == 0:
        return kernel, noise, np.zeros((1, 0))
    if not np.all(np.isfinite(bounds)):
        # bounds scale with the data (v = mean(y²)): an overflowing or underflowing v gives log bounds of ±inf
        raise ValueError(
            f"parameter {col + 1}: the hyperparameter bounds are not finite (log bounds {bounds.tolist()}), "
            "so the fit cannot start: the estimates' magnitudes overflow or underflow when squared; "
            "rescale the parameter's estimates or give finite noise_variance_bounds and kernel bounds"
        )
    matrices = prepare(kernel, data.positions)  # the kernel and its gradient as a function of theta

    def objective(x: NDArray) -> tuple[float, NDArray]:
        s2 = math.exp(x[p]) if free_noise else noise
        try:
            K, dK = matrices(x[:p])
            lml, grad = lml_of_matrices(K, dK, data, s2, prior_mean, col)
        except np.linalg.LinAlgError:
            return np.inf, np.zeros_like(x)
        return -lml, -(grad if free_noise else grad[:p])

    x0 = kernel.theta if not free_noise else np.append(kernel.theta, math.log(noise))
    if warm_start is None:
        starts = [np.clip(x0, bounds[:, 0], bounds[:, 1])]
        starts += [rng.uniform(bounds[:, 0], bounds[:, 1]) for _ in range(n_restarts)]
    else:
        warm = np.asarray(warm_start, dtype=float)
        if warm.ndim != 2 or warm.shape[0] < 1 or warm.shape[1] != bounds.shape[0] or not np.all(np.isfinite(warm)):
            raise ValueError(
                f"parameter {col + 1}: warm_start must be finite starts of shape (n_starts >= 1, {bounds.shape[0]}) "
                f"(log hyperparameters), got shape {warm.shape}"
            )
        starts = [np.clip(x, bounds[:, 0], bounds[:, 1]) for x in warm]
    best_x, best_f = None, np.inf
    optima = np.array(starts, dtype=float)
    # The matrices are tiny (n_u x n_u): threaded BLAS only adds synchronisation.
    # Measured on 2 shared cores: L-BFGS-B's setulb took ~4 ms per call with the
    # default OpenBLAS threads and ~0.05 ms single-threaded (a 7x slower fit).
    if not refine and warm_start is not None:
        with threadpool_limits(limits=1, user_api="blas"):  # as the search evaluates them (see below)
            values = [objective(x)[0] for x in starts]
        best_i = int(np.argmin(values))
        if not np.isfinite(values[best_i]):
            raise RuntimeError("no warm start has a finite likelihood (covariance not positive definite)")
        out = clone(kernel)
        out.theta = starts[best_i][:p]
        return out, (math.exp(starts[best_i][p]) if free_noise else noise), optima
    with threadpool_limits(limits=1, user_api="blas"):
        for i, x_start in enumerate(starts):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                res = scipy.optimize.minimize(objective, x_start, jac=True, method="L-BFGS-B", bounds=bounds)
            if np.isfinite(res.fun):
                optima[i] = res.x
            if np.isfinite(res.fun) and res.fun < best_f:
                best_x, best_f = res.x, float(res.fun)
    if best_x is None:
        raise RuntimeError("every optimiser start failed (covariance not positive definite); check the bounds")
    out = clone(kernel)
    out.theta = best_x[:p]
    return out, (math.exp(best_x[p]) if free_noise else noise), optima
