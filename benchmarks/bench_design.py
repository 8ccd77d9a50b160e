"""Benchmarks of gpff.design: fast exact greedy MI versus its literal evaluation.

Run: .venv/bin/python benchmarks/bench_design.py [--quick]

1. n̄ = 501 candidates on -0.25:0.001:0.25 m, reflective symmetric kernel
   k(p, p') = k_se(p, p') + k_se(p, -p') (article eq. 35), ℓ = 0.1 m, n = 4:
   precision method vs the literal per-candidate eq. (25)-(27) (target >= 300x). The literal
   method (≈ 40 s per step here) is run on every 10th candidate and the fast method's pick at each
   step; its whole cost is extrapolated from the measured cost per candidate evaluation (each
   evaluation of a step factorises matrices of the same sizes), and its argmax over the evaluated
   candidates is checked to be the fast pick at every step.
2. n̄ = 10,201 (101 x 101 grid on [-1, 1]², 2-D ARD SE kernel), n = 15:
   dense exact method (target < 30 s, peak memory < 3 GB) and the Kronecker
   grid path (target < 0.2 s, identical picks, asserted).
Every ratio is measured in the same run; problem sizes are printed.
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc

import numpy as np

from _common import best_time, mib, target, traced_peak
from gpff.design import TIE_RTOL, greedy_mutual_information, greedy_mutual_information_grid, nearest_candidates
from gpff.design._greedy import argmax_tied
from gpff.design._literal import _conditional_variance


def se_gram(a: np.ndarray, b: np.ndarray, length_scale: float, variance: float = 1.0) -> np.ndarray:
    """Squared-exponential Gram matrix of 1-D coordinates a (na,), b (nb,) in m."""
    return variance * np.exp(-0.5 * ((a[:, None] - b[None, :]) / length_scale) ** 2)


def reflective_cov(p: np.ndarray, length_scale: float, noise: float) -> np.ndarray:
    """Σ = k_se(p, p') + k_se(p, -p') + σ² I (eq. 35 mirrored about 0), shape (n̄, n̄)."""
    cov = se_gram(p, p, length_scale) + se_gram(p, -p, length_scale)
    cov[np.diag_indices_from(cov)] += noise
    return cov


def literal_subset(cov: np.ndarray, picks: np.ndarray, stride: int) -> tuple[list[np.ndarray], list[int], int]:
    """Literal eq. (25a), (25b) for every ``stride``-th candidate and the fast method's pick, step by step.

    The selected set follows the fast method's picks, so each step is the literal evaluation of that step.
    Returns per step the literal ln δ (NaN where not evaluated), the literal argmax among the evaluated
    candidates (eq. 27, same tie rule) and the number of candidate evaluations done.
    """
    n_candidates = cov.shape[0]
    selected: list[int] = []
    log_deltas, argmaxes, evaluated = [], [], 0
    for pick in picks:
        log_delta = np.full(n_candidates, np.nan)
        chosen = set(range(0, n_candidates, stride)) | {int(pick)}
        for p in sorted(chosen - set(selected)):
            rest = [q for q in range(n_candidates) if q != p and q not in selected]
            numerator = _conditional_variance(cov, p, selected)  # eq. (25a)
            denominator = _conditional_variance(cov, p, rest)  # eq. (25b)
            log_delta[p] = np.log(numerator) - np.log(denominator)
            evaluated += 1
        log_deltas.append(log_delta)
        argmaxes.append(int(argmax_tied(log_delta, TIE_RTOL)))
        selected.append(int(pick))
    return log_deltas, argmaxes, evaluated


def bench_1d(stride: int) -> None:
    p = np.round(np.arange(-250, 251) * 1e-3, 6)  # m
    length_scale, noise, n = 0.1, 1e-4, 4
    cov = reflective_cov(p, length_scale, noise)
    print(f"[1-D] n̄ = {p.size} candidates, reflective SE kernel ℓ = {length_scale} m, σ_f = 1, σ² = {noise}, n = {n}")
    peak_fast, _ = traced_peak(lambda: greedy_mutual_information(cov, n))
    t_fast, fast = best_time(lambda: greedy_mutual_information(cov, n), repeats=7)
    start = time.perf_counter()
    log_deltas, argmaxes, evaluated = literal_subset(cov, fast.indices, stride)
    t_part = time.perf_counter() - start
    full = sum(p.size - step for step in range(n))  # candidate evaluations of the whole literal method
    t_lit = t_part / evaluated * full
    assert argmaxes == fast.indices.tolist(), (argmaxes, fast.indices)
    dev = max(
        float(np.nanmax(np.abs(np.exp(ld) - fast.deltas[step]) / fast.deltas[step]))
        for step, ld in enumerate(log_deltas)
    )
    print(f"      fast (precision) method: {t_fast * 1e3:.2f} ms (best of 7), traced peak {mib(peak_fast)}")
    print(
        f"      literal eq. (25)-(27), measured on a subset: every {stride}th candidate and the fast pick, at each of "
        f"the {n} steps (the selected set following the fast picks): {evaluated} of the {full} candidate "
        f"evaluations, {t_part:.2f} s"
    )
    print(
        f"      literal, whole method extrapolated ({full} evaluations x {t_part / evaluated * 1e3:.1f} ms each, "
        f"the cost of one evaluation being the same for every candidate of a step): {t_lit:.1f} s"
    )
    print(
        f"      picks {p[fast.indices] * 1e3} mm; at every step the literal argmax over the evaluated candidates "
        f"is the fast pick; max relative deviation of δ(p) literal vs fast at the evaluated candidates: {dev:.1e}"
    )
    ratio = t_lit / t_fast
    print("      " + target("literal / fast ≥ 300x (literal extrapolated as above)", f"{ratio:.0f}x", ratio >= 300))
    first = nearest_candidates(p, [-0.24])
    cs1 = greedy_mutual_information(cov, 3, initial=first)
    print(
        f"      CS1-style: from -240 mm, 3 new picks -> {np.round(p[cs1.indices] * 1e3)} mm, gains {np.round(cs1.gains, 3)}"
    )


def bench_grid(quick: bool) -> None:
    side = 41 if quick else 101
    x1 = np.linspace(-1.0, 1.0, side)
    x2 = np.linspace(-1.0, 1.0, side)
    ell, noise, n = (0.3, 0.5), 1e-3, 15
    k1, k2 = se_gram(x1, x1, ell[0]), se_gram(x2, x2, ell[1])
    print(f"[2-D] n̄ = {side}x{side} = {side * side} candidates, ARD SE ℓ = {ell}, σ_f = 1, σ² = {noise}, n = {n}")
    t_grid, grid = best_time(lambda: greedy_mutual_information_grid([k1, k2], noise, n), repeats=5)
    print(f"      grid (Kronecker) path: {t_grid * 1e3:.1f} ms (best of 5)")
    print("      " + target(f"grid path, n̄ = {side * side}, n = {n} < 200 ms", f"{t_grid * 1e3:.1f} ms", t_grid < 0.2))
    cov = np.kron(k1, k2)
    cov[np.diag_indices_from(cov)] += noise
    print(f"      dense Σ built: {cov.nbytes / 2**20:.0f} MiB")
    tracemalloc.start()
    t0 = time.perf_counter()
    dense = greedy_mutual_information(cov, n)
    t_dense = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux reports KiB
    assert np.array_equal(dense.indices, grid.indices), (dense.indices, grid.indices)
    print(
        f"      dense exact method: {t_dense:.1f} s (one run); traced peak inside the call "
        f"{peak / 2**30:.2f} GiB + Σ itself {cov.nbytes / 2**30:.2f} GiB; process max RSS {rss / 2**30:.2f} GiB"
    )
    print("      " + target(f"dense path, n̄ = {side * side}, n = {n} < 30 s", f"{t_dense:.1f} s", t_dense < 30))
    print("      " + target("dense path, process peak memory < 3 GB", f"{rss / 1e9:.2f} GB", rss < 3e9))
    print(
        f"      picks identical (grid == dense): {grid.indices.tolist()}; max |Δgain| = "
        f"{np.max(np.abs(dense.gains - grid.gains)):.2e} nats; dense/grid time {t_dense / t_grid:.0f}x"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="41x41 grid instead of 101x101, literal on every 50th")
    parser.add_argument("--stride", type=int, default=None, help="literal MI on every STRIDE-th candidate (10)")
    args = parser.parse_args()
    bench_1d(args.stride or (50 if args.quick else 10))
    bench_grid(args.quick)


if __name__ == "__main__":
    main()
