"""Benchmark of gpff.loop against control.forced_response, measured in the same run.

Run:  .venv/bin/python benchmarks/bench_loop.py

Problem: N = 10,000 and 100,000 samples (ts = 1 ms), a 10th-order lightly damped
plant (free mass + 4 modes, ζ = 0.005–0.02) under a lead controller with low-pass
(closed loop of order 12). First call (a new loop: lifting, allocation) and steady
state are timed separately, with the ratio of each. Targets: ``ClosedLoop.simulate``
>= 50× faster than ``control.forced_response`` on the same discrete closed loop,
and SG applied to 10 basis columns in < 50 ms, both at N = 10⁵. Also reports the
worst deviation from forced_response (relative to each signal's peak) and a
block-length sweep (the automatic choice marked; docs of
``gpff.loop.lifted.choose_block_length``).

Every call runs on one BLAS thread (``ClosedLoop`` limits itself to one; the
baseline is limited likewise with threadpoolctl): on a shared 2-core machine a
second thread costs more than it gains.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial
from typing import Any

import control
import numpy as np
from threadpoolctl import threadpool_limits

from _common import best_time, mib, target, traced_peak
from gpff.loop import ClosedLoop
from gpff.loop.lifted import LARGE_SIGNALS, SCAN_COST

TS = 1e-3
N = 100_000
SIZES = (10_000, N)
N_COLUMNS = 10


def plant(mass: float = 1.0) -> control.StateSpace:
    """Free mass plus 4 lightly damped modes: 10th order, continuous."""
    freqs = 2 * np.pi * np.array([80.0, 150.0, 300.0, 420.0])
    zetas, gains = [0.005, 0.01, 0.02, 0.01], [0.3, -0.2, 0.1, 0.05]
    n = 2 + 2 * len(freqs)
    a, b, c = np.zeros((n, n)), np.zeros((n, 1)), np.zeros((1, n))
    a[0, 1], b[1, 0], c[0, 0] = 1.0, 1.0 / mass, 1.0
    for i, (w, z, g) in enumerate(zip(freqs, zetas, gains)):
        k = 2 + 2 * i
        a[k, k + 1], a[k + 1, k], a[k + 1, k + 1] = 1.0, -w * w, -2 * z * w
        b[k + 1, 0], c[0, k] = g / mass, 1.0
    return control.ss(a, b, c, 0.0)


def controller(mass: float = 1.0, bandwidth_hz: float = 10.0) -> control.StateSpace:
    """Lead filter (ratio 3) and a low-pass at 5× the bandwidth."""
    wc = 2 * np.pi * bandwidth_hz
    k = mass * wc**2 / 3
    return control.ss(control.tf([k * 3 / wc, k], [1 / (3 * wc), 1]) * control.tf([1], [1 / (5 * wc), 1]))


def rel_dev(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.max(np.abs(actual - expected)) / np.max(np.abs(expected)))


def first_and_best(fn: Callable[[], Any], repeats: int) -> tuple[float, float, Any]:
    """Wall time of the first call, the minimum over ``repeats`` further calls (s), and the first call's value."""
    start = time.perf_counter()
    value = fn()
    first = time.perf_counter() - start
    steady, _ = best_time(fn, repeats)
    return first, steady, value


def at_size(n_samples: int) -> dict[str, float]:
    """Measure simulate, SG on 10 columns and the baselines at N = ``n_samples``; print the rows."""
    rng = np.random.default_rng(0)
    r, f, v = (
        rng.standard_normal(n_samples),
        0.1 * rng.standard_normal(n_samples),
        1e-3 * rng.standard_normal(n_samples),
    )
    basis = rng.standard_normal((n_samples, N_COLUMNS))
    loop = ClosedLoop(plant(), controller(), ts=TS)  # a fresh loop: the first call lifts for this N
    sys_loop, inputs = loop.system, np.vstack([r, f, v])
    sg = control.feedback(loop.plant, loop.controller)
    few = 3 if n_samples <= 10_000 else 2  # forced_response takes seconds at N = 10⁵
    with threadpool_limits(limits=1, user_api="blas"):
        s_first, s_steady, trial = first_and_best(partial(loop.simulate, r, f, v), repeats=30)
        g_first, g_steady, j = first_and_best(partial(loop.process_sensitivity, basis), repeats=10)
        b_first, b_steady, ref = first_and_best(partial(control.forced_response, sys_loop, inputs=inputs), few)
        c_first, c_steady, ref_sg = first_and_best(partial(control.forced_response, sg, inputs=basis[:, 0]), few)
        peak_sim, _ = traced_peak(partial(loop.simulate, r, f, v))
        peak_sg, _ = traced_peak(partial(loop.process_sensitivity, basis))
        peak_ref, _ = traced_peak(partial(control.forced_response, sys_loop, inputs=inputs))
    outputs = ref.outputs
    devs = [rel_dev(getattr(trial, name), outputs[i]) for i, name in enumerate(["error", "output", "control"])]
    devs.append(rel_dev(j[:, 0], ref_sg.outputs))
    cols = N_COLUMNS
    rows = [
        ("simulate (r, f, v → e, y, u)", s_first, s_steady, b_first, b_steady, peak_sim, peak_ref),
        (f"SG on {cols} columns", g_first, g_steady, cols * c_first, cols * c_steady, peak_sg, None),
    ]
    for label, first, steady, base_first, base_steady, peak, peak_base in rows:
        print(
            f"  {n_samples:>7,}  {label:<28} {1e3 * first:>8.2f} {1e3 * steady:>8.2f}  {1e3 * base_first:>9.1f} "
            f"{1e3 * base_steady:>9.1f}  {base_first / first:>6.0f}x {base_steady / steady:>6.0f}x  "
            f"{mib(peak):>9} {'' if peak_base is None else mib(peak_base):>10}"
        )
    return {"sim": s_steady, "ratio": b_steady / s_steady, "sg": g_steady, "dev": max(devs), "n_states": loop.n_states}


def sweep(r: np.ndarray, f: np.ndarray, v: np.ndarray, basis: np.ndarray, chosen: set[tuple[str, int]]) -> None:
    """Times for fixed block lengths; * marks the automatic choice."""
    print(f"  {'L':>5} {'simulate':>10} {'SG x10':>10}")
    for length in [8, 16, 32, 64, 128, 256]:
        fixed = ClosedLoop(plant(), controller(), ts=TS, block_length=length)
        fixed.simulate(r, f, v)
        fixed.process_sensitivity(basis)
        t1, _ = best_time(partial(fixed.simulate, r, f, v), repeats=10)
        t2, _ = best_time(partial(fixed.process_sensitivity, basis), repeats=5)
        m1 = "*" if ("loop", length) in chosen else " "
        m2 = "*" if ("sg", length) in chosen else " "
        print(f"  {length:>5} {1e3 * t1:>9.2f}{m1} {1e3 * t2:>9.2f}{m2}")


def main() -> None:
    print(
        f"problem: ts = {TS:g} s, plant order 10 (free mass + 4 modes), lead controller with low-pass: closed loop "
        f"of order 12; SG on {N_COLUMNS} columns; white-noise inputs"
    )
    print(
        "times in ms: first call (a new ClosedLoop: lifting for this N, allocation) and steady state (best of 30 "
        "simulate, 10 SG; forced_response best of 3 at N = 10⁴, 2 at 10⁵), every call on 1 BLAS thread "
        "(as ClosedLoop runs); baseline control.forced_response on the same discrete closed loop; for SG the "
        f"baseline is {N_COLUMNS} x its time on one column (it filters one SISO signal at a time); peak memory: "
        "Python allocations during one call (tracemalloc)"
    )
    print(
        f"  {'N':>7}  {'':<28} {'first':>8} {'steady':>8}  {'fr first':>9} {'fr steady':>9}  {'ratio first, steady':>14}  "
        f"{'peak ours':>9} {'peak fr':>10}"
    )
    results = {n: at_size(n) for n in SIZES}
    big = results[N]
    dev = max(x["dev"] for x in results.values())
    print(
        "  "
        + target(
            "max deviation from forced_response (e, y, u, SG column 0; relative to the signal's peak) ≤ 1e-9",
            f"{dev:.1e}",
            dev <= 1e-9,
        )
    )
    print(
        "  "
        + target(f"simulate ≥ 50x faster than forced_response at N = {N:,}", f"{big['ratio']:.0f}x", big["ratio"] >= 50)
    )
    print(
        "  " + target(f"SG on {N_COLUMNS} columns at N = {N:,} < 50 ms", f"{1e3 * big['sg']:.2f} ms", big["sg"] < 0.05)
    )
    rng = np.random.default_rng(0)
    r, f, v = rng.standard_normal(N), 0.1 * rng.standard_normal(N), 1e-3 * rng.standard_normal(N)
    basis = rng.standard_normal((N, N_COLUMNS))
    loop = ClosedLoop(plant(), controller(), ts=TS)
    loop.simulate(r, f, v)
    loop.process_sensitivity(basis)
    with threadpool_limits(limits=1, user_api="blas"):
        print(
            f"block-length sweep at N = {N:,}, 1 BLAS thread (ms; * = the automatic choice). ClosedLoop runs on one "
            "BLAS thread whatever the process's setting, so only the block length L changes its times: SG on "
            f"{N_COLUMNS} columns ({N_COLUMNS}·N >= {LARGE_SIGNALS:,} samples) weighs the scan SCAN_COST = "
            f"{SCAN_COST:g} times (gpff.loop.lifted.choose_block_length); with weight 1 it chose L = 32"
        )
        sweep(r, f, v, basis, set(loop._lifted))


if __name__ == "__main__":
    main()
