"""Benchmark of gpff.trajectory: planning + sampling, and Profile.evaluate.

Run: .venv/bin/python benchmarks/bench_trajectory.py

1. Planning and sampling the CS1 profile (0.5 mm, ts = 1 ms, N = 654) and a
   long fifth-order move (N printed).
2. ``Profile.evaluate`` at 10^6 arbitrary times, against the baseline
   ``scipy.interpolate.PPoly`` holding the same piecewise polynomial (built in
   this run from the profile's own samples of the breakpoints), with its
   maximum deviation and the excess of each over the closed-form peak
   (PPoly evaluates at absolute time; evaluate() mirrors the second half),
   also for a slow move with short snap pulses (583 s, t1 = 0.2 ms).
Every ratio is measured in the same run; problem sizes are printed.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
from scipy.interpolate import PPoly

from _common import best_of
from gpff.trajectory import Profile, fifth_order, fourth_order


def ppoly_of(prof: Profile) -> PPoly:
    """The same piecewise polynomial as a PPoly (coefficients at every breakpoint)."""
    b = prof.breakpoints
    order = prof.order
    rows = np.array([[prof.evaluate(t, k) for k in range(order + 1)] for t in b[:-1]])
    coeffs = np.array([rows[:, k] / math.factorial(k) for k in range(order, -1, -1)])
    return PPoly(coeffs, b, extrapolate=False)


def main() -> None:
    t_cs1 = best_of(lambda: fourth_order(0.5e-3, 1e-3, 1e-2, 0.25, 20.0, 1e-3), 5)
    long = fifth_order(0.5, 0.05, 1.0, 50.0, 5e3, 5e5, 1e-4)
    t_long = best_of(lambda: fifth_order(0.5, 0.05, 1.0, 50.0, 5e3, 5e5, 1e-4), 3)
    print(f"fourth_order CS1 (N = 654): {t_cs1 * 1e3:.2f} ms")
    print(f"fifth_order 0.5 m, ts = 0.1 ms (N = {long.n_samples}): {t_long * 1e3:.1f} ms")

    rng = np.random.default_rng(0)
    slow = fourth_order(0.584, 1.0025e-3, 0.17, 2.45, 1.09e4, 0.0)  # 583 s cruise, 0.2 ms snap pulses
    cases = (
        (fourth_order(0.5e-3, 1e-3, 1e-2, 0.25, 20.0, 1e-3), "CS1"),
        (long, "long 5th order"),
        (slow, "slow 4th order"),
    )
    print(f"slow 4th order: T = {slow.duration:.1f} s, t1 = {slow.phase_durations[0] * 1e3:.3f} ms (ts = 0)")
    for prof, name in cases:
        t = np.sort(rng.uniform(0.0, prof.duration, 1_000_000))
        pp = ppoly_of(prof)
        n = prof.order - 1
        ours = best_of(partial(prof.evaluate, t, n), 5)
        base = best_of(partial(pp, t, nu=n), 5)
        dev = np.max(np.abs(prof.evaluate(t, n) - pp(t, nu=n))) / prof.peaks[n - 1]
        bound = prof.peaks[n - 1]
        b = prof.breakpoints
        dense = np.concatenate([b[:-1], 0.5 * (b[:-1] + b[1:]), np.nextafter(b[1:], 0.0)])  # where peaks are held
        excess_ours = np.max(np.abs(prof.evaluate(dense, n))) / bound - 1
        excess_pp = np.max(np.abs(pp(dense, nu=n))) / bound - 1
        print(
            f"{name}: evaluate(n={n}) at 1e6 times {ours * 1e3:.1f} ms, PPoly {base * 1e3:.1f} ms, "
            f"ratio {ours / base:.2f}x; max deviation {dev:.1e} (relative); "
            f"peak excess ours {excess_ours:.1e}, PPoly {excess_pp:.1e}"
        )


if __name__ == "__main__":
    main()
