"""gpff.envelope.error_envelope: the predicted servo error of a task and its posterior envelope (Fig. 12 for any task).

Oracles: direct simulation -- each posterior draw of the feedforward fed through the loop model's own
``simulate`` must give the envelope's error for that draw, and f at θ̄ ± k·σ the envelope's ``plus`` and
``minus``; for a frozen evaluation the independent-parameter closed form std_e = sqrt(Σ_l σ_l² (SGΨ_l)²);
and the spread of many draws (seeded; tolerance from their number) against the predicted std, frozen on
CS1's frozen loop and along a long move on its time-varying loop (a sensor that moves with the stroke).
"""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.gaussian_process import kernels as skk

from gpff.cases.cs1.config import CS1Config
from gpff.cases.cs1.setup import Setup
from gpff.envelope import error_envelope
from gpff.feedforward import PositionDependentFeedforward
from gpff.gp import ParameterModel
from gpff.kernels import ReflectiveSymmetric
from gpff.machines.beam_moving import moving_sensor_loop
from gpff.trajectory import fourth_order

TS = 1e-3


@pytest.fixture(scope="module")
def cs1():
    """CS1's set-up and a GP fitted on the exact optimum of the basis at 7 positions (a visible posterior std)."""
    setup = Setup(CS1Config())
    train = np.linspace(-0.25, 0.25, 7)
    optimum = []
    for p in train:
        loop = setup.loop(p)
        optimum.append(
            np.linalg.lstsq(loop.process_sensitivity(setup.psi), loop.sensitivity(setup.reference), rcond=None)[0]
        )
    kernels = [
        ReflectiveSymmetric(skk.ConstantKernel(1e-6) * skk.RBF(0.2)),
        ReflectiveSymmetric(skk.ConstantKernel(1e-9) * skk.RBF(0.08)),
    ]
    model = ParameterModel(kernels, mean=["constant", "zero"], noise_variance=[1e-12, 1e-18], optimizer=None)
    model.fit(train[:, None], np.array(optimum))
    return setup, PositionDependentFeedforward(model, setup.basis, domain=[[-0.25, 0.25]], ts=TS)


def peak_rel(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.max(np.abs(actual - expected)) / np.max(np.abs(expected)))


def test_frozen_envelope_against_direct_simulation_and_the_closed_form(cs1):
    setup, ff = cs1
    p, r = 0.11, setup.reference  # between training positions: σ well above zero
    loop = setup.loop(p)
    env = error_envelope(loop, ff, setup.profile, [p], k=1.0, at=np.array([p]), n_samples=2000, rng=3)
    band = ff.bounds(setup.profile, [p], k=1.0, at=np.array([p]))
    np.testing.assert_array_equal(env.mean, loop.simulate(r, band.mean).error)
    np.testing.assert_array_equal(env.plus, loop.simulate(r, band.upper).error)
    np.testing.assert_array_equal(env.minus, loop.simulate(r, band.lower).error)
    # closed form: independent parameters, e − ē = −Σ_l SGΨ_l δθ_l
    sg_psi = loop.process_sensitivity(setup.psi)  # (N, nθ)
    np.testing.assert_allclose(env.std, np.sqrt(sg_psi**2 @ band.theta_std**2), rtol=1e-10, atol=0)
    np.testing.assert_allclose(env.plus - env.mean, -sg_psi @ band.theta_std, atol=1e-12 * np.abs(env.mean).max())
    np.testing.assert_allclose(env.upper - env.lower, 2 * env.std, rtol=1e-12)
    # the draws: each is the loop's response to one posterior feedforward (the same draws as ff.samples)
    draws = ff.samples(setup.profile, [p], 2000, 3, at=np.array([p]))
    for j in (0, 1, 1999):
        assert peak_rel(env.samples[j], loop.simulate(r, draws[j]).error) < 1e-9
    busy = env.std > 0.2 * env.std.max()
    ratio = np.std(env.samples[:, busy], axis=0) / env.std[busy]
    assert np.all(np.abs(ratio - 1.0) < 5 / np.sqrt(2 * 2000)), (ratio.min(), ratio.max())
    assert env.std.max() > 1e-3 * np.abs(env.mean).max()  # the uncertainty is not negligible here


def test_envelope_along_a_long_move_on_the_time_varying_loop(cs1):
    setup, ff = cs1
    move = fourth_order(0.4, 2.0, 0.5, 20.0, 100.0, TS)
    r = np.asarray(move.position)
    loop = moving_sensor_loop(setup.config.beam, ff.path(move, [-0.2]), TS)
    env = error_envelope(loop, ff, move, [-0.2], k=2.0, at="along", n_samples=2000, rng=np.random.default_rng(8))
    np.testing.assert_array_equal(env.mean, loop.simulate(r, ff.along_trajectory(move, [-0.2])).error)
    np.testing.assert_array_equal(env.plus, loop.simulate(r, env.band.upper).error)
    draws = ff.samples(move, [-0.2], 2000, np.random.default_rng(8), at="along")
    for j in (0, 1999):
        assert peak_rel(env.samples[j], loop.simulate(r, draws[j]).error) < 1e-9
    busy = env.std > 0.2 * env.std.max()
    ratio = np.std(env.samples[:, busy], axis=0) / env.std[busy]
    assert np.all(np.abs(ratio - 1.0) < 5 / np.sqrt(2 * 2000)), (ratio.min(), ratio.max())
    # the envelope of the frozen evaluation at the start is another one (θ and its σ from −0.2 m only)
    frozen = error_envelope(loop, ff, move, [-0.2], k=2.0, at="start")
    assert peak_rel(frozen.std, env.std) > 0.1
    assert env.samples.shape == (2000, r.size) and frozen.samples is None


def test_bad_input_is_refused(cs1):
    setup, ff = cs1
    loop = setup.loop(0.0)
    with pytest.raises(ValueError, match="needs rng"):
        error_envelope(loop, ff, setup.profile, [0.0], n_samples=5)
    with pytest.raises(ValueError, match="n_samples"):
        error_envelope(loop, ff, setup.profile, [0.0], n_samples=-1)
    with pytest.raises(ValueError, match="k must be >= 0"):
        error_envelope(loop, ff, setup.profile, [0.0], k=-1.0)
    with pytest.raises(ValueError, match="loop model"):
        error_envelope(object(), ff, setup.profile, [0.0])
    slow = moving_sensor_loop(setup.config.beam, np.zeros(setup.reference.size), 2e-3)
    with pytest.raises(ValueError, match="the loop samples at 0.002 s"):
        error_envelope(slow, ff, setup.reference, [0.0])
    short = moving_sensor_loop(setup.config.beam, np.zeros(10), TS)
    with pytest.raises(ValueError, match="output matrices cover 10"):
        error_envelope(short, ff, setup.profile, [0.0])


def test_a_feedforward_without_ts_is_checked_against_the_profiles_ts(cs1):
    """Without ts on the feedforward, the profile's own sampling time is the task's: a loop at another is refused."""
    setup, ff = cs1
    loose = PositionDependentFeedforward(ff.model, setup.basis, domain=[[-0.25, 0.25]])  # no ts
    slow = moving_sensor_loop(setup.config.beam, np.zeros(setup.reference.size), 2e-3)
    with pytest.raises(ValueError, match="the loop samples at 0.002 s"):
        error_envelope(slow, loose, setup.profile, [0.0])  # the profile samples at 1 ms
    with pytest.raises(ValueError, match="sampling time is unknown"):
        error_envelope(setup.loop(0.0), loose, setup.reference, [0.0])  # a sampled array and no ts anywhere
    same = error_envelope(setup.loop(0.0), loose, setup.profile, [0.0])
    np.testing.assert_array_equal(same.mean, error_envelope(setup.loop(0.0), ff, setup.profile, [0.0]).mean)
