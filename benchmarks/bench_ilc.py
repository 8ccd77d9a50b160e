"""Benchmark: one ILCBF trial update, J = SĜΨ by filtering (gpff) vs the dense lifted-matrix formulation.

Run: ``PYTHONPATH=src .venv/bin/python benchmarks/bench_ilc.py``

Problem: the 10th-order plant and lead controller of ``bench_loop.py`` (closed loop of order 12, ts = 1 ms)
serve as machine and model; the reference is a sum of two raised cosines over the trial (0.5 mm and 0.125 mm peak to peak,
one and two periods), the basis Ψ = [r̈, r⁗] (θ = [k_fa, k_fs], as in CS1), θ_j = [0.9, 1e-4],
at N = 2,000 and 10,000 samples.

One trial update, both ways, from the same θ_j:

- filtering (what :class:`gpff.ilc.ILCBF` does): the trial error e_j = ``ClosedLoop.simulate(r, Ψθ_j).error``,
  J = ``ClosedLoop.process_sensitivity(Ψ)`` (block-lifted state-space recursion, never an N×N matrix), then
  :func:`gpff.ilc.update` (the least-squares step θ_{j+1} = Q θ_j + L e_j);
- dense lifted formulation (the baseline): the impulse responses of S and SG (Markov parameters
  h[0] = D, h[k] = C A^(k-1) B by a recursion over k) laid out as the N×N lower-triangular Toeplitz
  matrices of S and SG, then e_j = S r − SG Ψθ_j, J = SG Ψ, and the same :func:`gpff.ilc.update`.

Printed for each N: the time of each path (filtering: best of 3 after a first call; dense: best of 3 at
N = 2,000, one run at N = 10,000, each run under tracemalloc, whose cost per allocation is negligible for
its few large arrays; split into building the matrices and using them), the ratio, the largest deviation of J and of θ_{j+1} between the two (relative to the largest
entry), and the peak memory Python allocates during each path (tracemalloc; numpy arrays count).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg
from threadpoolctl import threadpool_limits

from _common import best_time, mib, target, traced_peak
from bench_loop import TS, controller, plant
from gpff.ilc import update
from gpff.loop import ClosedLoop

SIZES = (2_000, 10_000)
DENSE_REPEATS = {2_000: 3, 10_000: 1}  # the dense update at N = 10⁴ takes seconds: run once
THETA = np.array([0.9, 1e-4])  # kg, kg s²


def reference(n_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Position r (N,) in m and basis Ψ = [r̈, r⁗] (N, 2): two raised cosines, 0.5 mm and 0.125 mm peak to peak."""
    w = 2 * np.pi / (n_samples * TS)
    t = np.arange(n_samples) * TS
    r, acc, snap = np.zeros(n_samples), np.zeros(n_samples), np.zeros(n_samples)
    for harmonic, amplitude in ((1, 0.25e-3), (2, 0.0625e-3)):
        wh = harmonic * w
        r += amplitude * (1 - np.cos(wh * t))
        acc += amplitude * wh**2 * np.cos(wh * t)
        snap -= amplitude * wh**4 * np.cos(wh * t)
    return r, np.column_stack([acc, snap])


def markov(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, n_samples: int) -> np.ndarray:
    """Impulse response h (N,) of a SISO discrete system: h[0] = D, h[k] = C A^(k-1) B."""
    h = np.empty(n_samples)
    h[0] = d[0, 0]
    x = b[:, 0].copy()
    for k in range(1, n_samples):
        h[k] = c[0] @ x
        x = a @ x
    return h


def lifted_matrix(h: np.ndarray) -> np.ndarray:
    """The N×N lower-triangular Toeplitz matrix of impulse response h (N,)."""
    return scipy.linalg.toeplitz(h, np.zeros_like(h))


def filtering(loop: ClosedLoop, r: np.ndarray, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """gpff's update: e_j and J by block-lifted filtering; returns θ_{j+1} and J."""
    error = loop.simulate(r, psi @ THETA).error
    jpsi = loop.process_sensitivity(psi)
    return update(THETA, error, jpsi, psi), jpsi


def dense(loop: ClosedLoop, r: np.ndarray, psi: np.ndarray, timings: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """The dense lifted formulation; returns θ_{j+1} and J, and puts the build and use times into ``timings``."""
    start = time.perf_counter()
    n_samples = r.shape[0]
    s_mat = lifted_matrix(markov(*loop._subsystem("s"), n_samples))
    sg_mat = lifted_matrix(markov(*loop._subsystem("sg"), n_samples))
    built = time.perf_counter()
    error = s_mat @ r - sg_mat @ (psi @ THETA)
    jpsi = sg_mat @ psi
    theta = update(THETA, error, jpsi, psi)
    timings["build"], timings["use"] = built - start, time.perf_counter() - built
    return theta, jpsi


def rel_dev(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.max(np.abs(actual - expected)) / np.max(np.abs(expected)))


def measure(loop: ClosedLoop, n_samples: int) -> float:
    """Time both paths at N = ``n_samples``, print one row; returns the worst relative deviation."""
    r, psi = reference(n_samples)
    with threadpool_limits(limits=1, user_api="blas"):
        filtering(loop, r, psi)  # first call: the lifted matrices of this N are built and cached
        t_filter, (theta_f, j_f) = best_time(lambda: filtering(loop, r, psi), repeats=3)
        peak_filter, _ = traced_peak(lambda: filtering(loop, r, psi))
        parts: dict[str, float] = {}
        best = {"build": np.inf, "use": np.inf, "total": np.inf}
        for _ in range(DENSE_REPEATS[n_samples]):
            started = time.perf_counter()
            peak_dense, (theta_d, j_d) = traced_peak(lambda: dense(loop, r, psi, parts))
            best["total"] = min(best["total"], time.perf_counter() - started)
            best["build"], best["use"] = min(best["build"], parts["build"]), min(best["use"], parts["use"])
    ratio = best["total"] / t_filter
    dev_j, dev_theta = rel_dev(j_f, j_d), rel_dev(theta_f, theta_d)
    print(
        f"  {n_samples:>6,}  {t_filter * 1e3:>7.2f} ms  {best['total'] * 1e3:>9.1f} ms "
        f"({best['build'] * 1e3:.0f} + {best['use'] * 1e3:.0f})  {ratio:>6.0f}x  {dev_j:>9.1e}  "
        f"{dev_theta:>9.1e}  {mib(peak_filter):>14}  {mib(peak_dense):>11}  {mib(2 * n_samples**2 * 8):>14}"
    )
    return max(dev_j, dev_theta)


def main() -> None:
    loop = ClosedLoop(plant(), controller(), ts=TS)
    print(
        f"closed loop of order {loop.n_states} (plant order 10), ts = {TS:g} s; Ψ = [r̈, r⁗] (2 columns); "
        "one trial update from the same θ_j; BLAS on 1 thread (threadpoolctl)"
    )
    print(
        f"  {'N':>6}  {'filtering':>10}  {'dense (build + use) [ms]':>24}  {'ratio':>7}  {'max dev J':>9}  "
        f"{'max dev θ':>9}  {'peak filtering':>14}  {'peak dense':>11}  {'2 N×N matrices':>14}"
    )
    worst = max(measure(loop, n) for n in SIZES)
    print(
        "  "
        + target(
            "filtering and dense lifted formulation agree (max relative deviation of J and θ_{j+1}) ≤ 1e-9",
            f"{worst:.1e}",
            worst <= 1e-9,
        )
    )


if __name__ == "__main__":
    main()
