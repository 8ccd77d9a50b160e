"""Benchmark: ParameterModel fit on CS2-sized data versus scikit-learn on the raw data.

Problem: 5 feedforward parameters, 15 positions x 8 repeated estimates (N = 120)
in 2-D, SE-ARD kernels, 5 seeded restarts.  Baseline measured in the same run:
``GaussianProcessRegressor`` fitted on the raw 120 points per parameter with the
same kernel, the same bounds, a WhiteKernel for the noise (same bounds) and the
same number of restarts, started from the same initial values. Printed: the time of each (best of 3),
the ratio, the peak memory Python allocates during one fit (tracemalloc, a separate run), and the log
marginal likelihood each reaches.  Both run with single-threaded BLAS (as ParameterModel
does internally), so the ratio compares the algorithms, not thread contention.

Run: ``.venv/bin/python benchmarks/bench_gp.py``
"""

from __future__ import annotations

import warnings

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, WhiteKernel
from sklearn.gaussian_process.kernels import ConstantKernel as C
from threadpoolctl import threadpool_limits

from _common import best_of, mib, target, traced_peak
from gpff.gp import ParameterModel, aggregate

N_PARAMS, N_POS, N_REP, N_RESTARTS, REPEATS = 5, 15, 8, 5, 3


def make_data(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Positions (120, 2) in normalised units and estimates (120, 5)."""
    rng = np.random.default_rng(seed)
    U = rng.uniform(-1.0, 1.0, (N_POS, 2))
    P = np.repeat(U, N_REP, axis=0)
    x, y = P[:, 0], P[:, 1]
    truth = np.column_stack(
        [1.0 + 0.02 * np.sin(3 * x), 0.5 + 0.1 * y**2, 0.01 * x * y, 2.0 + 0.05 * np.cos(2 * y), 0.1 * x]
    )
    return P, truth + 1e-3 * rng.standard_normal(truth.shape)


def main() -> None:
    P, Y = make_data()
    model = ParameterModel(n_restarts=N_RESTARTS, random_state=0)
    t_ours = best_of(lambda: model.fit(P, Y), REPEATS)

    widths = np.ptp(P, axis=0)
    data = aggregate(P, Y)
    pooled = data.sum_squares / (data.n_total - data.n_unique)

    def sklearn_fit() -> list[float]:
        lml = []
        for col in range(N_PARAMS):
            # ParameterModel's defaults, written out: same start, same bounds
            v = float(np.mean(Y[:, col] ** 2))
            se = RBF(widths * np.sqrt(0.1), np.column_stack([widths / 100, widths * 10]))
            kernel = C(v, (1e-3 * v, 1e2 * v)) * se
            kernel += WhiteKernel(float(pooled[col]), (1e-6 * v, 10.0 * v))
            gpr = GaussianProcessRegressor(kernel, alpha=0.0, n_restarts_optimizer=N_RESTARTS, random_state=0)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                gpr.fit(P, Y[:, col])
            lml.append(gpr.log_marginal_likelihood_value_)
        return lml

    with threadpool_limits(limits=1, user_api="blas"):
        t_sk = best_of(sklearn_fit, REPEATS)
        peak_sk, sk_lml = traced_peak(sklearn_fit)
    peak_ours, _ = traced_peak(lambda: ParameterModel(n_restarts=N_RESTARTS, random_state=0).fit(P, Y))

    print(
        f"problem: {N_PARAMS} parameters, {N_POS} positions x {N_REP} estimates (N = {N_POS * N_REP}), d = 2, "
        f"SE-ARD, 1 + {N_RESTARTS} starts per parameter; best of {REPEATS}"
    )
    print(f"  {'':<44} {'time [ms]':>10}  {'peak memory':>12}")
    print(f"  {'ParameterModel.fit (aggregated exact LML)':<44} {t_ours * 1e3:>10.1f}  {mib(peak_ours):>12}")
    print(f"  {'baseline: sklearn GPR fit on the raw 120 points':<44} {t_sk * 1e3:>10.1f}  {mib(peak_sk):>12}")
    print(
        f"  ratio sklearn / ours: {t_sk / t_ours:.1f}x  (peak memory: Python allocations during one fit, tracemalloc)"
    )
    print("  " + target("ParameterModel.fit, 5 parameters, N = 120 < 2000 ms", f"{t_ours * 1e3:.0f} ms", t_ours < 2.0))
    print("log marginal likelihood (same raw-data objective), ours vs sklearn:")
    for col in range(N_PARAMS):
        print(f"  parameter {col}: {model.log_marginal_likelihood_[col]:12.4f}  {sk_lml[col]:12.4f}")


if __name__ == "__main__":
    main()
