"""Tests of gpff.loop.scheduled: the closed loop with a sample-by-sample plant output matrix.

Oracles: the frozen :class:`gpff.loop.ClosedLoop` (a constant schedule is the frozen loop), and for a
schedule that switches once, the two frozen loops simulated by ``control.forced_response`` one after
the other with the closed-loop state handed over at the switch (the closed loops share the states
[x_G; x_C], only C_G differs). The beam-specific oracles (CS1's frozen loops, an open-loop closed
form for a moving sensor) are in tests/machines/test_beam_moving.py.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from gpff.loop import ClosedLoop
from gpff.loop.scheduled import ScheduledOutputLoop

TS = 1e-3


def modal_plant() -> control.StateSpace:
    """Free mass (1 kg) and 3 modes (40, 110, 230 Hz), continuous, SISO; C is the 'sensor at the centre'."""
    freqs, zetas, gains = 2 * np.pi * np.array([40.0, 110.0, 230.0]), [0.05, 0.05, 0.05], [0.5, -0.3, 0.2]
    n = 8
    a, b, c = np.zeros((n, n)), np.zeros((n, 1)), np.zeros((1, n))
    a[0, 1], b[1, 0], c[0, 0] = 1.0, 1.0, 1.0
    for i, (w, z, g) in enumerate(zip(freqs, zetas, gains)):
        k = 2 + 2 * i
        a[k, k + 1], a[k + 1, k], a[k + 1, k + 1] = 1.0, -w * w, -2 * z * w
        b[k + 1, 0], c[0, k] = g, 1.0
    return control.ss(a, b, c, 0.0)


def lead(mass: float = 1.0, bandwidth_hz: float = 8.0) -> control.StateSpace:
    """Lead filter (ratio 3, with feedthrough) and a low-pass at 5x the bandwidth, continuous."""
    wc = 2 * np.pi * bandwidth_hz
    k = mass * wc**2 / 3
    return control.ss(control.tf([k * 3 / wc, k], [1 / (3 * wc), 1]) * control.tf([1, 0.5 * wc], [1, 5 * wc]))


def sensor_rows(n: int, k0: int | None = None) -> np.ndarray:
    """Output rows (n, 1, 8): modal gains that drift with the sample (or switch once at k0)."""
    t = np.arange(n) / n
    if k0 is not None:
        t = np.where(np.arange(n) < k0, 0.1, 0.9)
    rows = np.zeros((n, 1, 8))
    rows[:, 0, 0] = 1.0
    rows[:, 0, 2] = np.cos(np.pi * t)
    rows[:, 0, 4] = 1.0 - 2.0 * t
    rows[:, 0, 6] = 0.5 * np.sin(2 * np.pi * t)
    return rows


def signals(n: int, seed: int, axes: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * TS
    r = 1e-3 * (1 - np.cos(2 * np.pi * t / (n * TS)))
    r = np.column_stack([r * (1 + 0.3 * a) for a in range(axes)]) if axes > 1 else r
    f = 0.05 * np.sin(2 * np.pi * 7 * t) + 0.05 * np.sin(2 * np.pi * 40 * t)  # 40 Hz: the first mode
    f = np.column_stack([f * (1 - 0.4 * a) for a in range(axes)]) if axes > 1 else f
    v = 1e-7 * rng.standard_normal(r.shape)
    return r, f, v


def peak_rel(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.max(np.abs(actual - expected)) / np.max(np.abs(expected)))


def test_a_constant_schedule_is_the_frozen_closed_loop() -> None:
    n = 700
    row = sensor_rows(n)[333]
    plant = modal_plant()
    frozen = ClosedLoop(control.ss(plant.A, plant.B, row, plant.D), lead(), ts=TS)
    loop = ScheduledOutputLoop(plant, lead(), np.repeat(row[None], n, axis=0), ts=TS)
    r, f, v = signals(n, 1)
    a, b = frozen.simulate(r, f, v), loop.simulate(r, f, v)
    for name in ("error", "output", "control"):
        assert peak_rel(getattr(b, name), getattr(a, name)) < 1e-12, name
    cols = np.column_stack([f, np.cos(np.arange(n) * 0.01)])
    assert peak_rel(loop.process_sensitivity(cols), frozen.process_sensitivity(cols)) < 1e-12
    assert peak_rel(loop.sensitivity(cols * 1e-3), frozen.sensitivity(cols * 1e-3)) < 1e-12
    np.testing.assert_array_equal(loop.frozen(5).A, frozen.A)  # the same discretisation, bit for bit
    np.testing.assert_array_equal(loop.plant.A, frozen.plant.A)


def test_mimo_with_feedthrough_constant_schedule_is_the_frozen_loop() -> None:
    """Two axes, D_G ≠ 0 and D_C ≠ 0: the algebraic loop is solved as close_loop does."""
    a = np.array([[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]], dtype=float)
    b = np.array([[0, 0], [1.0, 0.2], [0, 0], [0.1, 0.5]])
    c = np.array([[1.0, 0, 0.1, 0], [0.05, 0, 1.0, 0]])
    d = np.array([[1e-4, 0], [2e-5, 3e-4]])
    plant = control.ss(a, b, c, d)
    ctrl = control.append(lead(1.0, 6.0), lead(2.0, 6.0))
    n = 500
    frozen = ClosedLoop(plant, ctrl, ts=TS)
    loop = ScheduledOutputLoop(plant, ctrl, np.repeat(c[None], n, axis=0), ts=TS)
    r, f, v = signals(n, 2, axes=2)
    x, y = frozen.simulate(r, f, v), loop.simulate(r, f, v)
    for name in ("error", "output", "control"):
        assert peak_rel(getattr(y, name), getattr(x, name)) < 1e-12, name


def test_a_switching_schedule_is_the_two_frozen_loops_with_the_state_handed_over() -> None:
    n, k0 = 800, 300
    rows = sensor_rows(n, k0)
    plant, ctrl = modal_plant(), lead()
    loop = ScheduledOutputLoop(plant, ctrl, rows, ts=TS)
    r, f, v = signals(n, 3)
    trial = loop.simulate(r, f, v)
    # oracle: python-control on the frozen closed loops, state handed over at k0
    first = ClosedLoop(control.ss(plant.A, plant.B, rows[0], plant.D), ctrl, ts=TS).system
    second = ClosedLoop(control.ss(plant.A, plant.B, rows[-1], plant.D), ctrl, ts=TS).system
    inputs = np.vstack([r, f, v])  # (3, N): [r; f; v]
    one = control.forced_response(first, inputs=inputs[:, : k0 + 1], return_x=True)
    two = control.forced_response(second, inputs=inputs[:, k0:], X0=one.states[:, k0])
    expected = np.hstack([one.outputs[:, :k0], two.outputs])  # [e; y; u]
    for i, name in enumerate(("error", "output", "control")):
        assert peak_rel(getattr(trial, name), expected[i]) < 1e-10, name
    # and it is not the frozen loop of either half
    frozen = ClosedLoop(control.ss(plant.A, plant.B, rows[0], plant.D), ctrl, ts=TS).simulate(r, f, v)
    assert peak_rel(trial.error, frozen.error) > 0.01


def test_a_drifting_schedule_differs_from_every_frozen_loop_and_is_linear() -> None:
    n = 600
    rows = sensor_rows(n)
    loop = ScheduledOutputLoop(modal_plant(), lead(), rows, ts=TS)
    r, f, v = signals(n, 4)
    trial = loop.simulate(r, f, v)
    for k in (0, n // 2, n - 1):
        assert peak_rel(trial.error, loop.frozen(k).simulate(r, f, v).error) > 1e-3  # vs 1e-12 for the same schedule
    # linear in the inputs: e = S r − SG f (v = 0), u = C e + f
    clean = loop.simulate(r, f)
    np.testing.assert_allclose(
        clean.error, loop.sensitivity(r) - loop.process_sensitivity(f), atol=1e-12 * np.abs(r).max()
    )
    np.testing.assert_allclose(clean.error, r - clean.output, atol=1e-15)


def test_bad_input_is_refused() -> None:
    plant, ctrl = modal_plant(), lead()
    rows = sensor_rows(50)
    with pytest.raises(ValueError, match="output_matrices must have shape"):
        ScheduledOutputLoop(plant, ctrl, rows[:, :, :5], ts=TS)
    with pytest.raises(ValueError, match="output_matrices must have shape"):
        ScheduledOutputLoop(plant, ctrl, np.zeros((0, 1, 8)), ts=TS)
    bad = rows.copy()
    bad[3, 0, 2] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        ScheduledOutputLoop(plant, ctrl, bad, ts=TS)
    with pytest.raises(ValueError, match="ts is required"):
        ScheduledOutputLoop(plant, ctrl, rows)
    loop = ScheduledOutputLoop(plant, ctrl, rows[:, 0, :], ts=TS)  # (N, n_states) for one axis
    assert loop.n_samples == 50 and loop.output_matrices.shape == (50, 1, 8)
    with pytest.raises(ValueError, match="51 samples but the loop's output matrices cover 50"):
        loop.simulate(np.zeros(51), np.zeros(51))
    with pytest.raises(ValueError, match="NaN"):
        loop.simulate(np.full(50, np.nan), np.zeros(50))
    with pytest.raises(ValueError, match="single-axis"):
        loop.simulate(np.zeros((50, 2)), np.zeros((50, 2)))
    with pytest.raises(ValueError, match="sample index"):
        loop.frozen(50)
    with pytest.raises(ValueError, match="read-only"):
        loop.output_matrices[0, 0, 0] = 2.0
