"""The twin's physics and simulation against independent oracles.

Oracles: python-control (``forced_response`` on a pure-mass loop discretised and
closed by python-control itself), a per-sample RK4 integration of the continuous
nonlinear equations with zero-order-hold forces (substeps ts/20), the true motor
constants, and seeded repeatability.
"""

from __future__ import annotations

import math
import time

import control
import numpy as np
import pytest

from gpff.basis import sample_reference
from gpff.ilc import ILCBF
from gpff.loop import ClosedLoop
from gpff.machines import Machine
from gpff.machines.wirebonder import (
    NotConvergedError,
    WirebonderParams,
    WirebonderTwin,
    cs2_basis,
    cs2_reference,
    frozen_loop,
    kmfc_ratio,
    to_physical,
)
from gpff.machines.wirebonder.plant import axis_controller, loop_matrices, mechanics
from gpff.machines.wirebonder.simulate import _Lifts, simulate_trial

PAR = WirebonderParams()
TS = PAR.ts


@pytest.fixture(scope="module")
def reference() -> np.ndarray:
    return sample_reference(cs2_reference(TS), TS)


@pytest.fixture(scope="module")
def mass_feedforward(reference: np.ndarray) -> np.ndarray:
    acc = np.gradient(np.gradient(reference, TS, axis=0), TS, axis=0)
    return acc * [PAR.moving_mass_x, PAR.moving_mass_y]


def _pure_mass_loop_error(mass: float, bandwidth: float, r: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """e and u of a pure mass under lead + PI feedback, built and simulated by python-control alone."""
    wc = 2 * math.pi * bandwidth
    wz, wp, wi = wc / PAR.lead_ratio, wc * PAR.lead_ratio, wc / PAR.integrator_ratio
    k = mass * wc**2 / PAR.lead_ratio
    c = control.tf([k / wz, k], [1 / wp, 1]) * control.tf([1, wi], [1, 0])
    g = control.tf([1], [mass, 0, 0])
    cd = control.sample_system(control.ss(c), TS, method="zoh")
    gd = control.sample_system(control.ss(g), TS, method="zoh")
    # inputs (r, f) → outputs (e, u): e = r − G(u), u = C e + f
    sys = control.interconnect(
        [
            control.ss(gd.A, gd.B, gd.C, gd.D, TS, inputs="u", outputs="y", name="g"),
            control.ss(cd.A, cd.B, cd.C, cd.D, TS, inputs="e", outputs="uc", name="c"),
            control.summing_junction(["r", "-y"], "e", dt=TS),
            control.summing_junction(["uc", "f"], "u", dt=TS),
        ],
        inputs=["r", "f"],
        outputs=["e", "u"],
    )
    t = np.arange(r.shape[0]) * TS
    resp = control.forced_response(sys, t, np.vstack([r, f]))
    return resp.outputs[0], resp.outputs[1]


def test_rigid_body_limit_equals_a_pure_mass_loop(reference, mass_feedforward):
    """No ripple, friction or head coupling: each axis is a mass under its own loop (python-control oracle)."""
    rigid = PAR.replace(
        ripple_x=(0.0, 0.0),
        ripple_y=(0.0, 0.0),
        gap_tilt_y=0.0,
        gap_bow_y=0.0,
        coulomb_x=0.0,
        coulomb_y=0.0,
        viscous_x=0.0,
        viscous_y=0.0,
        head_coupling=0.0,
    )
    twin = WirebonderTwin(rigid, noise=False)
    f = 0.9 * mass_feedforward  # a mass error, so the feedback works
    trial = twin.run_trial(to_physical([0.4, -0.7]), reference, f)
    for a, (mass, bw) in enumerate(
        ((rigid.moving_mass_x, rigid.bandwidth_x), (rigid.moving_mass_y, rigid.bandwidth_y))
    ):
        e, u = _pure_mass_loop_error(mass, bw, reference[:, a], f[:, a])
        np.testing.assert_allclose(trial.error[:, a], e, rtol=0, atol=1e-10 * np.max(np.abs(e)))
        np.testing.assert_allclose(trial.control[:, a], u, rtol=0, atol=1e-10 * np.max(np.abs(u)))
    assert np.max(np.abs(trial.head)) < 1e-15  # decoupled: the head stays at rest


def test_frozen_twin_equals_its_frozen_loop(reference, mass_feedforward):
    """With K frozen during the move and no Coulomb, the twin is the linear frozen loop exactly."""
    twin = WirebonderTwin(noise=False, friction=False, ripple=False)
    p = to_physical([-0.6, 0.3])
    trial = twin.run_trial(p, reference, mass_feedforward)
    expected = frozen_loop(p).simulate(reference, mass_feedforward)
    np.testing.assert_allclose(trial.error, expected.error, rtol=0, atol=1e-12 * np.max(np.abs(expected.error)))
    assert trial.iterations == 1


def _rk4_reference(params, position, r, f, disturbance, substeps=20):
    """Per-sample nonlinear recursion: digital controllers, continuous plant by RK4 with ZOH commands."""
    a_mech, b_mech = mechanics(params)
    ctrl = [
        control.sample_system(axis_controller(m, bw, params), params.ts, method="zoh")
        for m, bw in (
            (params.moving_mass_x, params.bandwidth_x),
            (params.moving_mass_y, params.bandwidth_y),
            (params.head_inertia, params.bandwidth_z),
        )
    ]
    xc = [np.zeros(c.nstates) for c in ctrl]
    s = np.zeros(6)
    fc = np.array([params.coulomb_x, params.coulomb_y])
    h = params.ts / substeps
    n = r.shape[0]
    errors = np.empty((n, 2))

    def rhs(t, state, u, uz):
        ratio = kmfc_ratio(position + state[:2], params)
        force = ratio * u - fc * np.tanh(state[3:5] / params.coulomb_velocity) + disturbance(t)
        return a_mech @ state + b_mech @ np.array([force[0], force[1], uz])

    for k in range(n):
        eps = np.array([r[k, 0] - s[0], r[k, 1] - s[1], -s[2]])
        errors[k] = eps[:2]
        uc = np.empty(3)
        for i, c in enumerate(ctrl):
            uc[i] = (c.C @ xc[i] + c.D[:, 0] * eps[i])[0]
            xc[i] = c.A @ xc[i] + c.B[:, 0] * eps[i]
        u, uz = uc[:2] + f[k], uc[2]
        t = k * params.ts
        for _ in range(substeps):
            k1 = rhs(t, s, u, uz)
            k2 = rhs(t + h / 2, s + h / 2 * k1, u, uz)
            k3 = rhs(t + h / 2, s + h / 2 * k2, u, uz)
            k4 = rhs(t + h, s + h * k3, u, uz)
            s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += h
    return errors


def test_simulation_matches_a_fine_step_rk4_reference(reference, mass_feedforward):
    """The fixed-point method (Simpson's rule over each sample) against RK4 on the continuous equations (ripple, Coulomb, disturbance)."""
    position = to_physical([0.55, -0.35])
    f = 0.95 * mass_feedforward
    freq, amp = np.array([7.0, 13.0]), np.array([0.05, -0.03])

    def disturbance(t):
        return amp * np.sin(2 * math.pi * freq * t)

    half = np.arange(2 * reference.shape[0] + 1) * (TS / 2)
    lifts = _Lifts(loop_matrices(PAR, kmfc_ratio(position, PAR)))
    n = reference.shape[0]
    result = simulate_trial(lifts, PAR, position, reference, f, np.zeros((n, 2)), disturbance(half[:, None]))
    expected = _rk4_reference(PAR, position, reference, f, disturbance)
    scale = np.max(np.abs(expected), axis=0)
    rel = np.max(np.abs(result.error - expected), axis=0) / scale
    print(
        f"\nfixed-point twin vs RK4 (ts/20): max |Δe| / max |e| = {rel[0]:.2e} (x), {rel[1]:.2e} (y); "
        f"{result.iterations} iterations"
    )
    assert np.all(rel < 1e-6)
    # and the nonlinearity matters at this level: the frozen-K linear loop is much further off
    frozen = frozen_loop(position).simulate(reference, f)
    assert np.all(np.max(np.abs(frozen.error - expected), axis=0) / scale > 30 * rel)


def test_seeds_are_reproducible_and_noise_free_is_noise_free(reference, mass_feedforward):
    p = to_physical([0.1, 0.2])
    a, b, c = WirebonderTwin(seed=5), WirebonderTwin(seed=5), WirebonderTwin(seed=6)
    ta = [a.run_trial(p, reference, mass_feedforward).error for _ in range(2)]
    tb = [b.run_trial(p, reference, mass_feedforward).error for _ in range(2)]
    tc = c.run_trial(p, reference, mass_feedforward).error
    np.testing.assert_array_equal(ta[0], tb[0])
    np.testing.assert_array_equal(ta[1], tb[1])
    assert not np.array_equal(ta[0], ta[1])  # trials differ from one another
    assert not np.array_equal(ta[0], tc)
    resumed = WirebonderTwin(seed=5, start_trial=1).run_trial(p, reference, mass_feedforward).error
    np.testing.assert_array_equal(resumed, ta[1])
    quiet = a.noise_free()
    e1 = quiet.run_trial(p, reference, mass_feedforward).error
    e2 = quiet.run_trial(p, reference, mass_feedforward).error
    np.testing.assert_array_equal(e1, e2)
    # the noise is of the stated size: the difference of two noisy trials minus the noise-free one
    spread = np.std(ta[0] - e1, axis=0)
    assert np.all(spread > PAR.noise_std) and np.all(spread < 20 * PAR.noise_std)
    assert isinstance(a, Machine)


def test_loops_are_stable_over_the_whole_range():
    grid = np.linspace(-1, 1, 11)
    for x in grid:
        for y in grid:
            loop = frozen_loop(to_physical([x, y]))
            assert np.max(np.abs(loop.poles())) < 1.0
    twin = WirebonderTwin()
    assert isinstance(twin.nominal_loop(), ClosedLoop)
    assert np.max(np.abs(twin.nominal_loop().poles())) < 1.0


@pytest.mark.parametrize(
    ("change", "field"), [({"lead_ratio": 1.02}, "lead_ratio"), ({"head_coupling": 0.69, "bandwidth_z": 20.0}, "head")]
)
def test_unstable_loop_is_refused_naming_the_setting(change, field):
    with pytest.raises(ValueError, match="unstable") as info:
        WirebonderTwin(PAR.replace(**change))
    assert field in str(info.value)


def test_bad_trial_inputs(reference, mass_feedforward):
    twin = WirebonderTwin(noise=False)
    with pytest.raises(ValueError, match="outside the stroke"):
        twin.run_trial([0.026, 0.0], reference, mass_feedforward)
    with pytest.raises(ValueError, match="2 dimensions"):
        twin.run_trial([0.0, 0.0], reference[:, 0], mass_feedforward[:, 0])
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        twin.run_trial([0.0, 0.0], np.zeros((10, 3)), np.zeros((10, 3)))
    with pytest.raises(ValueError, match="samples"):
        twin.run_trial([0.0, 0.0], reference, mass_feedforward[:-1])
    with pytest.raises(ValueError, match="seed"):
        WirebonderTwin(seed=-1)


def test_ilcbf_converges_at_the_centre_on_the_noisy_twin():
    twin = WirebonderTwin(seed=11)
    ref = cs2_reference(TS)
    ilc = ILCBF(cs2_basis(), twin.nominal_loop(), n_trials=14)
    start = time.perf_counter()
    history = ilc.run(twin, np.zeros(2), ref)
    elapsed = time.perf_counter() - start
    norms = history.error_2norm
    floor = np.median(norms[8:])
    print(
        f"\nILCBF at the centre: error 2-norm {norms[0]:.3g} → {norms[7]:.3g} (trial 8) → floor {floor:.3g} m; "
        f"{1e3 * elapsed / ilc.n_trials:.2f} ms per trial incl. the update ({history.errors.shape[1]} samples)"
    )
    assert norms[7] < 1.25 * floor
    assert floor < 0.05 * norms[0]
    # the acceleration parameters approach the moving masses scaled by K_nominal/K at the centre
    ratio = kmfc_ratio(np.zeros(2), PAR)
    theta = history.estimates(9).mean(axis=0)
    np.testing.assert_allclose(theta[[0, 2]], [PAR.moving_mass_x / ratio[0], PAR.moving_mass_y / ratio[1]], rtol=0.01)
    # the estimates scatter from trial to trial (noise and disturbances), as in the article's Fig. 14
    assert np.all(np.std(history.estimates(9)[:, [0, 2]], axis=0) > 0)


def test_trial_timing_is_printed(reference, mass_feedforward):
    twin = WirebonderTwin(seed=1)
    p = to_physical([0.2, 0.2])
    twin.run_trial(p, reference, mass_feedforward)
    best = math.inf
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(10):
            trial = twin.run_trial(p, reference, mass_feedforward)
        best = min(best, (time.perf_counter() - start) / 10)
    print(f"\none CS2 trial ({reference.shape[0]} samples, {trial.iterations} iterations): {1e3 * best:.2f} ms")
    assert trial.iterations >= 2


def test_iteration_cap_is_reported(reference, mass_feedforward):
    twin = WirebonderTwin(noise=False, max_iterations=2)
    with pytest.raises(NotConvergedError, match="max_iterations"):
        twin.run_trial(np.zeros(2), reference, mass_feedforward)


def test_trial_disturbance_has_the_stated_size_and_starts_at_rest():
    twin = WirebonderTwin(seed=3)
    n = 4000  # 0.4 s: several periods of the slowest component
    draws = [twin.trial_noise(n, k) for k in range(60)]
    v = np.stack([d[0] for d in draws])
    dist = np.stack([d[1] for d in draws])
    assert dist.shape == (60, 2 * n + 1, 2)
    np.testing.assert_allclose(np.std(v), PAR.noise_std, rtol=0.02)
    assert np.all(dist[:, 0] == 0.0)
    # RMS of the fluctuation about each trial's mean, pooled: the stated disturbance_std within sampling scatter
    rms = np.sqrt(np.mean((dist - dist.mean(axis=1, keepdims=True)) ** 2))
    assert 0.6 * PAR.disturbance_std < rms < 1.4 * PAR.disturbance_std
    assert np.all(WirebonderTwin(noise=False).trial_noise(10, 0)[1] == 0.0)


def test_trial_carries_the_head_and_force_read_only(reference, mass_feedforward):
    trial = WirebonderTwin(noise=False).run_trial(np.zeros(2), reference, mass_feedforward)
    assert trial.head.shape == (reference.shape[0],) and trial.force.shape == reference.shape
    assert np.max(np.abs(trial.head)) > 0  # the head coupling excites z
    with pytest.raises(ValueError):
        trial.head[0] = 1.0
    # the force balances the motion: its mean over the move ≈ zero net impulse at rest at both ends
    assert abs(np.sum(trial.force[:, 0]) * TS) < 1e-3 * np.max(np.abs(trial.force[:, 0])) * reference.shape[0] * TS
