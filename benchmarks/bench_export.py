"""Benchmark: evaluating an exported θ(p) -- the compiled C for one position, and the Python path for 10⁶.

Problem: a 2-D model of 15 training positions (8 repeated estimates each), 2 parameters, SE-ARD kernels
(``ConstantKernel * RBF([ℓx, ℓy])``), hyperparameters fixed. Targets: one θ(p) evaluation of the compiled
C (both parameters, posterior mean) under 2 µs; the Python path (:meth:`gpff.export.ExportedModel.predict`,
mean) over 10⁶ positions under 1 s.

Baselines measured in the same run: for the C, the same C call with the posterior variance as well; for the
Python path, scikit-learn's ``GaussianProcessRegressor.predict`` of the same two GPs (fitted with the same
kernels and noise, ``optimizer=None``, on the per-position means) and gpff's ``ParameterModel.predict``.
BLAS runs single-threaded (the machine is shared), so the ratios compare algorithms.

Run: ``PYTHONPATH=src .venv/bin/python benchmarks/bench_export.py`` (needs gcc).
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF
from sklearn.gaussian_process.kernels import ConstantKernel as C
from threadpoolctl import threadpool_limits

from _common import best_of, mib, target, traced_peak
from gpff.basis import Basis
from gpff.export import load_json, write_c, write_json
from gpff.feedforward import PositionDependentFeedforward
from gpff.gp import ParameterModel

N_POS, N_REP, N_QUERY, N_CALLS = 15, 8, 1_000_000, 2_000_000
DOMAIN = [[-0.15, 0.15], [-0.1, 0.1]]

DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "model.h"

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(void)
{
    const long n = %(calls)d;
    double p[2], th[GPFF_N_PARAMETERS], var[GPFF_N_PARAMETERS], sink = 0.0, t0, t1, t2;
    long i;
    t0 = now();
    for (i = 0; i < n; ++i) {
        p[0] = -0.15 + 0.3 * (double)(i %% 1000) / 999.0;
        p[1] = -0.1 + 0.2 * (double)((i / 1000) %% 1000) / 999.0;
        gpff_theta(p, th, NULL);
        sink += th[0] + th[1];
    }
    t1 = now();
    for (i = 0; i < n; ++i) {
        p[0] = -0.15 + 0.3 * (double)(i %% 1000) / 999.0;
        p[1] = -0.1 + 0.2 * (double)((i / 1000) %% 1000) / 999.0;
        gpff_theta(p, th, var);
        sink += th[0] + var[1];
    }
    t2 = now();
    printf("%%.6e %%.6e %%.17g\n", (t1 - t0) / (double)n, (t2 - t1) / (double)n, sink);
    return 0;
}
"""


def make_model(seed: int = 0) -> ParameterModel:
    rng = np.random.default_rng(seed)
    lo, hi = np.array(DOMAIN).T
    U = lo + (hi - lo) * rng.uniform(size=(N_POS, 2))
    P = np.repeat(U, N_REP, axis=0)
    truth = np.column_stack([0.157 + 0.01 * np.sin(20 * P[:, 0]) * P[:, 1], 2e-5 * np.cos(15 * P[:, 1])])
    Y = truth + rng.standard_normal(truth.shape) * [1e-4, 1e-7]
    kernels = [C(1e-4) * RBF([0.1, 0.08]), C(4e-10) * RBF([0.12, 0.06])]
    return ParameterModel(kernels, mean=["constant", "zero"], noise_variance=[1e-8, 1e-14], optimizer=None).fit(P, Y)


def main() -> None:
    model = make_model()
    ff = PositionDependentFeedforward(model, Basis.derivatives([2, 4]), domain=DOMAIN, ts=1e-3)
    rng = np.random.default_rng(1)
    lo, hi = np.array(DOMAIN).T
    Q = lo + (hi - lo) * rng.uniform(size=(N_QUERY, 2))
    print(f"problem: d = 2, {N_POS} training positions x {N_REP} estimates, 2 parameter GPs (C * RBF-ARD)")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        exported = load_json(write_json(ff, work / "model.json"))
        _, source = write_c(ff, work / "model")
        (work / "bench.c").write_text(DRIVER % {"calls": N_CALLS}, encoding="utf-8")
        gcc = shutil.which("gcc") or "gcc"
        flags = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
        subprocess.run([gcc, *flags, "-o", str(work / "bench"), str(source), str(work / "bench.c"), "-lm"], check=True)
        out = subprocess.run([str(work / "bench")], capture_output=True, text=True, check=True).stdout.split()
    t_c, t_c_var = float(out[0]), float(out[1])
    print(f"C (gcc -O2), one θ(p) evaluation, both parameters: {t_c * 1e6:.3f} µs")
    print(f"  baseline, the same call with the posterior variance: {t_c_var * 1e6:.3f} µs ({t_c_var / t_c:.2f}x)")
    print(
        "  " + target("C, one θ(p) evaluation of the 15-position 2-D model < 2 µs", f"{t_c * 1e6:.3f} µs", t_c < 2e-6)
    )

    with threadpool_limits(limits=1, user_api="blas"):
        t_py = best_of(lambda: exported.predict(Q))
        t_gpff = best_of(lambda: model.predict(Q))
        data = model.data_
        gprs = []
        for col in range(2):
            alpha = model.noise_variance_[col] / data.counts
            gpr = GaussianProcessRegressor(model.kernels_[col], alpha=alpha, optimizer=None)
            gprs.append(gpr.fit(data.positions, data.means[:, col] - model.prior_mean_[col]))
        t_sk = best_of(lambda: [g.predict(Q) for g in gprs])
        sk_mean = np.column_stack([g.predict(Q[:1000]) + model.prior_mean_[c] for c, g in enumerate(gprs)])
    assert np.allclose(sk_mean, exported.predict(Q[:1000]), rtol=1e-9), "the baseline predicts another model"
    peak_py, _ = traced_peak(lambda: exported.predict(Q))
    print(f"Python, ExportedModel.predict (mean) at {N_QUERY:,} positions: {t_py:.3f} s, peak memory {mib(peak_py)}")
    print(f"  baseline sklearn GaussianProcessRegressor.predict, same GPs: {t_sk:.3f} s ({t_sk / t_py:.2f}x ours)")
    print(f"  gpff ParameterModel.predict, same GPs:                      {t_gpff:.3f} s ({t_gpff / t_py:.2f}x ours)")
    print("  (peak memory: Python allocations during one call, tracemalloc; the C evaluation allocates nothing)")
    print("  " + target(f"Python, {N_QUERY:,} positions < 1 s", f"{t_py:.3f} s", t_py < 1.0))


if __name__ == "__main__":
    main()
