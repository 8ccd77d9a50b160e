"""Tests of gpff.machines.beam_moving: CS1's beam with a sensor that moves during the trial.

Oracles: CS1's own frozen loops (:meth:`gpff.cases.cs1.setup.Setup.loop`: a sensor that stays put is the
frozen loop, the same discretisation bit for bit), and the closed-form open-loop step response of the
modal beam (rigid body F t²/(2m), each excited mode b_i F/ω_i² (1 − e^{−ζωt}(cos ω_d t + ζ/√(1−ζ²) sin ω_d t)))
read by a sensor at the moving p(t): y(t) = x_r(t) + Σ φ_i(p(t)) q_i(t), exact at the samples for a
zero-order-hold step.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from gpff.cases.cs1.config import CS1Config
from gpff.cases.cs1.setup import Setup
from gpff.loop.scheduled import ScheduledOutputLoop
from gpff.machines.beam import FlexibleBeam
from gpff.machines.beam_moving import moving_sensor_loop
from gpff.trajectory import fourth_order


@pytest.fixture(scope="module")
def setup() -> Setup:
    return Setup(CS1Config())


def rel(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.linalg.norm(actual - expected) / np.linalg.norm(expected))


def test_output_matrix_is_the_plants_c(setup: Setup) -> None:
    beam = setup.config.beam
    p = np.array([-0.25, -0.11, 0.0, 0.07, 0.25])
    rows = beam.output_matrix(p)
    assert rows.shape == (5, 1, beam.plant(0.0).nstates)
    for i, x in enumerate(p):
        np.testing.assert_array_equal(rows[i], np.asarray(beam.plant(x).C))
    assert beam.output_matrix(0.1).shape == (1, rows.shape[2])


@pytest.mark.parametrize("p", [-0.25, -0.1, 0.0, 0.173, 0.25])
def test_a_sensor_that_stays_put_is_cs1s_frozen_loop(setup: Setup, p: float) -> None:
    ts = setup.config.ts
    r = setup.reference
    f = setup.psi @ np.array([0.157, -1.5e-5])  # near the optimum: a small error, the hardest to match
    loop = moving_sensor_loop(setup.config.beam, np.full(r.size, p), ts)
    frozen = setup.loop(p)
    np.testing.assert_array_equal(loop.plant.A, frozen.plant.A)
    np.testing.assert_array_equal(loop.plant.B, frozen.plant.B)
    np.testing.assert_array_equal(loop.controller.A, frozen.controller.A)
    a, b = frozen.simulate(r, f), loop.simulate(r, f)
    assert rel(b.output, a.output) < 1e-12 and rel(b.control, a.control) < 1e-12
    # e = r − y is some 300x smaller than y with this feedforward: the rounding of y (1e-15) shows 300x larger
    assert rel(b.error, a.error) < 1e-11
    assert np.linalg.norm(b.error - a.error) < 1e-14 * np.linalg.norm(r)


def test_a_moving_sensor_in_open_loop_reads_the_closed_form_step_response() -> None:
    beam, ts, n, force = FlexibleBeam(), 1e-3, 400, 0.2
    p = np.linspace(-0.25, 0.25, n) ** 3 / 0.25**2  # sweeps the whole beam, slowly at the centre
    zero = control.ss([], [], [], [[0.0]], ts)  # no feedback: u = f
    loop = ScheduledOutputLoop(beam.plant(0.0), zero, beam.output_matrix(p), ts=ts)
    y = loop.simulate(np.zeros(n), np.full(n, force)).output
    t = np.arange(n) * ts
    expected = force * t**2 / (2 * beam.mass)
    sym = np.flatnonzero(beam.mode_symmetry())
    omega = 2 * np.pi * beam.natural_frequencies()
    for i in sym:
        w, z, b = omega[i], beam.damping_ratios()[i], beam.input_gains()[i]
        wd = w * np.sqrt(1 - z * z)
        q = b * force / w**2 * (1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / np.sqrt(1 - z * z) * np.sin(wd * t)))
        expected = expected + beam.mode_shape(i, p) * q
    assert rel(y, expected) < 1e-10
    # the flexible part read at the moving sensor is not the one read at a fixed sensor
    still = ScheduledOutputLoop(beam.plant(0.0), zero, beam.output_matrix(np.full(n, p[0])), ts=ts)
    flexible = y - force * t**2 / (2 * beam.mass)
    fixed = still.simulate(np.zeros(n), np.full(n, force)).output - force * t**2 / (2 * beam.mass)
    assert rel(fixed, flexible) > 0.5


def test_a_long_move_is_not_the_frozen_loop_of_its_start(setup: Setup) -> None:
    ts = setup.config.ts
    move = fourth_order(0.4, 2.0, 0.5, 20.0, 100.0, ts)
    r = np.asarray(move.position)
    f = setup.basis.matrix(move, ts=ts) @ np.array([0.157, 0.0])
    moving = moving_sensor_loop(setup.config.beam, -0.2 + r, ts).simulate(r, f)
    frozen = setup.loop(-0.2).simulate(r, f)
    assert rel(moving.error, frozen.error) > 0.1


def test_bad_input_is_refused(setup: Setup) -> None:
    beam = setup.config.beam
    with pytest.raises(ValueError, match="must lie on the beam"):
        moving_sensor_loop(beam, [0.0, 0.1, 0.26], 1e-3)
    with pytest.raises(ValueError, match="NaN"):
        moving_sensor_loop(beam, [0.0, np.nan], 1e-3)
    with pytest.raises(ValueError, match=r"shape \(N,\) or \(N, 1\)"):
        moving_sensor_loop(beam, np.zeros((4, 2)), 1e-3)
    with pytest.raises(ValueError, match=r"shape \(N,\) or \(N, 1\)"):
        moving_sensor_loop(beam, [], 1e-3)
    with pytest.raises(ValueError, match="ts must be > 0"):
        moving_sensor_loop(beam, [0.0], 0.0)
    with pytest.raises(ValueError, match="FlexibleBeam"):
        moving_sensor_loop("beam", [0.0], 1e-3)  # type: ignore[arg-type]
    loop = moving_sensor_loop(beam, np.zeros((7, 1)), 1e-3)
    assert loop.n_samples == 7
    with pytest.raises(ValueError, match="8 samples but the loop's output matrices cover 7"):
        loop.simulate(np.zeros(8), np.zeros(8))
