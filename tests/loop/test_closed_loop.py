"""Tests of gpff.loop (closed-loop simulation) and gpff.loop.lifted (block-lifted simulation).

Oracles: ``control.forced_response`` on the same discrete closed loop,
``control.feedback`` realisations of S and SG, frequency responses computed
from the plant and controller alone, a literal per-sample recursion of a mass
with PD control, and closed forms (steady-state errors, perfect feedforward).
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from gpff.loop import ClosedLoop, Trial
from gpff.loop.lifted import choose_block_length, lift, simulate_lifted

TS = 1e-3


# ---------------------------------------------------------------------- systems
def modal_plant(mass: float = 1.0) -> control.StateSpace:
    """Free mass plus 4 lightly damped modes (ζ 0.005–0.02): 10th order, SISO, continuous."""
    freqs = 2 * np.pi * np.array([80.0, 150.0, 300.0, 420.0])
    zetas = [0.005, 0.01, 0.02, 0.01]
    gains = [0.3, -0.2, 0.1, 0.05]
    n = 2 + 2 * len(freqs)
    a, b, c = np.zeros((n, n)), np.zeros((n, 1)), np.zeros((1, n))
    a[0, 1], b[1, 0], c[0, 0] = 1.0, 1.0 / mass, 1.0
    for i, (w, z, g) in enumerate(zip(freqs, zetas, gains)):
        k = 2 + 2 * i
        a[k, k + 1], a[k + 1, k], a[k + 1, k + 1] = 1.0, -w * w, -2 * z * w
        b[k + 1, 0], c[0, k] = g / mass, 1.0
    return control.ss(a, b, c, 0.0)


def lead(mass: float = 1.0, bandwidth_hz: float = 10.0) -> control.StateSpace:
    """Lead filter (ratio 3) with a low-pass at 5× the bandwidth, continuous."""
    wc = 2 * np.pi * bandwidth_hz
    k = mass * wc**2 / 3
    return control.ss(control.tf([k * 3 / wc, k], [1 / (3 * wc), 1]) * control.tf([1], [1 / (5 * wc), 1]))


def mimo_plant() -> control.StateSpace:
    """Two coupled axes sharing 3 lightly damped modes: 10th order, 2×2, continuous."""
    n = 10
    a, b, c = np.zeros((n, n)), np.zeros((n, 2)), np.zeros((2, n))
    minv = np.array([[1.0, 0.1], [0.1, 0.5]])  # coupled rigid-body inverse mass, 1/kg
    for ax in range(2):
        a[2 * ax, 2 * ax + 1] = 1.0
        b[2 * ax + 1] = minv[ax]
        c[ax, 2 * ax] = 1.0
    modes = [
        (90.0, 0.005, [0.2, 0.1], [1.0, 0.5]),
        (200.0, 0.01, [0.1, -0.1], [0.3, 1.0]),
        (350.0, 0.02, [0.05, 0.05], [1.0, 1.0]),
    ]
    for i, (f, z, bi, ci) in enumerate(modes):
        k, w = 4 + 2 * i, 2 * np.pi * f
        a[k, k + 1], a[k + 1, k], a[k + 1, k + 1] = 1.0, -w * w, -2 * z * w
        b[k + 1], c[:, k] = bi, ci
    return control.ss(a, b, c, np.zeros((2, 2)))


def mimo_controller() -> control.StateSpace:
    return control.append(lead(1.0, 8.0), lead(2.0, 8.0))


@pytest.fixture(scope="module")
def siso() -> ClosedLoop:
    return ClosedLoop(modal_plant(), lead(), ts=TS)


@pytest.fixture(scope="module")
def mimo() -> ClosedLoop:
    return ClosedLoop(mimo_plant(), mimo_controller(), ts=TS)


def rel_err(actual: np.ndarray, expected: np.ndarray) -> float:
    """Worst absolute deviation relative to the expected signal's peak."""
    return float(np.max(np.abs(actual - expected)) / np.max(np.abs(expected)))


def forced(sys: control.StateSpace, u: np.ndarray) -> np.ndarray:
    """forced_response with time along axis 0: (N, m) → (N, p)."""
    return control.forced_response(sys, inputs=np.atleast_2d(u.T), squeeze=False).outputs.T


# ---------------------------------------------------------------------- exactness
def test_siso_matches_forced_response(siso: ClosedLoop) -> None:
    assert siso.n_states >= 12 and siso.n_axes == 1
    assert 0.999 < np.max(np.abs(siso.poles())) < 1.0  # lightly damped, stable
    rng = np.random.default_rng(1)
    n = 4000
    r, f, v = rng.standard_normal((3, n))
    trial = siso.simulate(r, f, v)
    ref = forced(siso.system, np.column_stack([r, f, v]))
    for i, name in enumerate(["error", "output", "control"]):
        assert rel_err(getattr(trial, name), ref[:, i]) < 1e-9, name


def test_mimo_matches_forced_response(mimo: ClosedLoop) -> None:
    assert mimo.n_axes == 2 and mimo.n_states == 14
    rng = np.random.default_rng(2)
    n = 2500
    r, f, v = (rng.standard_normal((n, 2)) for _ in range(3))
    trial = mimo.simulate(r, f, v)
    ref = forced(mimo.system, np.hstack([r, f, v]))
    for i, name in enumerate(["error", "output", "control"]):
        for ax in range(2):
            assert rel_err(getattr(trial, name)[:, ax], ref[:, 2 * i + ax]) < 1e-9, (name, ax)


@pytest.mark.parametrize("block_length", [1, 7, 64, 999, 5000])
def test_block_length_not_dividing_n(siso: ClosedLoop, block_length: int) -> None:
    rng = np.random.default_rng(3)
    n = 1000  # not a multiple of 7, 64, 999; shorter than 5000
    r, f = rng.standard_normal((2, n))
    fixed = ClosedLoop(modal_plant(), lead(), ts=TS, block_length=block_length)
    ref = forced(siso.system, np.column_stack([r, f, np.zeros(n)]))
    trial = fixed.simulate(r, f)
    assert rel_err(trial.error, ref[:, 0]) < 1e-9
    cols = rng.standard_normal((n, 3))
    sg = control.feedback(siso.plant, siso.controller)
    filtered = fixed.process_sensitivity(cols)
    for j in range(3):
        assert rel_err(filtered[:, j], forced(sg, cols[:, j : j + 1])[:, 0]) < 1e-9


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 150),
    length=st.integers(1, 40),
    k=st.integers(1, 3),
    seed=st.integers(0, 2**31 - 1),
)
def test_lifted_matches_literal_recursion(n: int, length: int, k: int, seed: int) -> None:
    """Any N, L, K and a random stable MIMO system with feedthrough (p=2, m=3)."""
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((4, 4))
    a *= 0.95 / np.max(np.abs(np.linalg.eigvals(a)))
    b, c, d = rng.standard_normal((4, 3)), rng.standard_normal((2, 4)), rng.standard_normal((2, 3))
    u = rng.standard_normal((n, 3, k))
    y = simulate_lifted(lift(a, b, c, d, length), u)
    assert y.shape == (n, 2, k)
    expected = np.empty_like(y)
    for col in range(k):  # literal per-sample recursion
        x = np.zeros(4)
        for t in range(n):
            expected[t, :, col] = c @ x + d @ u[t, :, col]
            x = a @ x + b @ u[t, :, col]
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-11 * max(1.0, np.max(np.abs(expected))))


def test_lifted_defective_transition() -> None:
    """A Jordan block (defective A, no eigenbasis): powers by multiplication stay exact."""
    a = np.array([[0.97, 1.0, 0.0], [0.0, 0.97, 1.0], [0.0, 0.0, 0.97]])
    b, c, d = np.array([[0.0], [0.0], [1.0]]), np.array([[1.0, 0.0, 0.0]]), np.array([[0.0]])
    u = np.random.default_rng(11).standard_normal((700, 1, 2))
    expected = np.stack([scipy.signal.dlsim((a, b, c, d, 1.0), u[:, :, j])[1] for j in range(2)], axis=2)
    for length in [8, 64, 256]:
        assert rel_err(simulate_lifted(lift(a, b, c, d, length), u), expected) < 1e-12


def test_choose_block_length() -> None:
    for args in [(100_000, 12, 1, 1), (100_000, 14, 2, 3), (10, 12, 1, 1), (1, 0, 1, 1), (10**7, 40, 1, 1)]:
        length = choose_block_length(*args)
        assert length & (length - 1) == 0 and 8 <= length <= 1024
    assert choose_block_length(10, 12, 1, 1) <= 16  # no longer than the signal needs
    assert choose_block_length(100_000, 14, 2, 3) < choose_block_length(
        100_000, 12, 1, 1
    )  # more channels, shorter blocks
    # many columns of long signals: the scan is weighted (SCAN_COST), blocks get longer; small problems keep theirs
    assert choose_block_length(100_000, 12, 1, 1, 10) > choose_block_length(100_000, 12, 1, 1) == 32
    assert choose_block_length(654, 9, 2, 3, 1) == 8 and choose_block_length(10_000, 12, 1, 1, 10) == 32


# ---------------------------------------------------------------------- loop identities
def identity(n_axes: int, dt: float) -> control.StateSpace:
    return control.ss(np.zeros((0, 0)), np.zeros((0, n_axes)), np.zeros((n_axes, 0)), np.eye(n_axes), dt)


@pytest.mark.parametrize("which", ["siso", "mimo"])
def test_error_identity_with_separate_s_and_sg(which: str, request: pytest.FixtureRequest) -> None:
    """e = S r − SG f − S v with S and SG realised independently by control.feedback."""
    cl: ClosedLoop = request.getfixturevalue(which)
    na = cl.n_axes
    s = control.feedback(identity(na, cl.ts), cl.plant * cl.controller)
    sg = control.feedback(cl.plant, cl.controller)
    rng = np.random.default_rng(4)
    n = 2000
    r, f, v = (rng.standard_normal((n, na)) for _ in range(3))
    f *= 0.1
    trial = cl.simulate(r[:, 0] if na == 1 else r, f[:, 0] if na == 1 else f, v[:, 0] if na == 1 else v)
    expected = forced(s, r) - forced(sg, f) - forced(s, v)
    assert rel_err(trial.error.reshape(n, na), expected) < 1e-9
    assert rel_err(cl.process_sensitivity(f).reshape(n, na), forced(sg, f)) < 1e-9
    assert rel_err(cl.sensitivity(r).reshape(n, na), forced(s, r)) < 1e-9
    u_expected = trial.control.reshape(n, na) - f  # u − f = C e
    assert rel_err(forced(cl.controller, trial.error.reshape(n, na)), u_expected) < 1e-9


def closed_loop_frequency_response(g: np.ndarray, c: np.ndarray) -> np.ndarray:
    """[r f v] → [e y u] from G(z) and C(z) alone, (3na, 3na) complex."""
    eye = np.eye(g.shape[0])
    s = np.linalg.inv(eye + g @ c)
    return np.block(
        [
            [s, -s @ g, -s],
            [g @ c @ s, s @ g, -g @ c @ s],
            [c @ s, eye - c @ s @ g, -c @ s],
        ]
    )


def test_mimo_transfer_functions_and_feedthrough() -> None:
    """Discrete 2×2 TFs (entry-wise realisation, no slycot) with D_G, D_C ≠ 0 (algebraic loop)."""
    plant = control.tf(
        [[[0.2, 0.1], [0.05]], [[0.03], [0.3, -0.1]]], [[[1, -0.9], [1, -0.5]], [[1, -0.7], [1, -0.8]]], TS
    )
    controller = control.tf([[[0.8, -0.4], [0.1]], [[0.0], [0.6, -0.2]]], [[[1, 0], [1]], [[1], [1, 0]]], TS)
    cl = ClosedLoop(plant, controller)
    assert cl.ts == TS and cl.n_axes == 2
    sys = cl.system
    for freq in [0.3, 5.0, 60.0, 400.0]:  # Hz, up to near Nyquist (500 Hz)
        zz = np.exp(2j * np.pi * freq * TS)
        expected = closed_loop_frequency_response(plant(zz), controller(zz))
        np.testing.assert_allclose(sys(zz), expected, rtol=1e-10, atol=1e-12)


def _lead(mass: float, bandwidth_hz: float) -> control.TransferFunction:
    wc = 2 * math.pi * bandwidth_hz
    k = mass * wc**2 / 3
    return control.tf([k * 3 / wc, k], [1 / (3 * wc), 1])


@pytest.mark.parametrize("coupling", [0.5, 1.0])
def test_coupled_rigid_body_mimo_tf_plant_is_realised_minimally(coupling: float) -> None:
    """G = M/s² with a shared double integrator per entry: the entry-wise stack has hidden modes at z = 1.

    coupling 1.0 makes M rank 1 (McMillan degree 2); 0.5 leaves it full rank (degree 4). The loop
    must be accepted (it is stable) and equal the one built from the plant's state-space form.
    """
    m = np.array([[1.0, coupling], [coupling, 1.0]])
    plant_tf = control.tf([[[m[i, j]] for j in range(2)] for i in range(2)], [[[1, 0, 0]] * 2] * 2)
    degree = 2 * int(np.linalg.matrix_rank(m))
    a = np.zeros((4, 4))
    a[0, 2] = a[1, 3] = 1.0
    plant_ss = control.ss(a, np.vstack([np.zeros((2, 2)), m]), np.hstack([np.eye(2), np.zeros((2, 2))]), 0.0)
    lead = _lead(1.0, 4.0)
    controller = control.tf(
        [[lead.num[0][0], [0.0]], [[0.0], lead.num[0][0]]], [[lead.den[0][0], [1.0]], [[1.0], lead.den[0][0]]]
    )
    if coupling == 1.0:  # a rank-1 plant cannot be stabilised on both axes: only its realisation is checked
        from gpff.loop.realise import mimo_tf_to_ss

        assert mimo_tf_to_ss(plant_tf).nstates == degree
        return
    cl_tf, cl_ss = ClosedLoop(plant_tf, controller, ts=TS), ClosedLoop(plant_ss, controller, ts=TS)
    assert cl_tf.n_states == degree + 2
    for f in [0.2, 4.0, 50.0, 300.0]:
        zz = np.exp(2j * np.pi * f * TS)
        np.testing.assert_allclose(cl_tf.system(zz), cl_ss.system(zz), rtol=1e-9, atol=1e-12)


def test_flexible_stage_given_as_a_mimo_tf_equals_its_state_space_form() -> None:
    """Collocated 2-axis stage: rigid body M⁻¹/s² plus two rank-one modes φφᵀ/(s² + 2ζωs + ω²), one shared denominator."""
    modes = [(2 * np.pi * 200.0, 0.02, np.array([1.0, 0.4])), (2 * np.pi * 600.0, 0.02, np.array([-0.3, 1.0]))]
    minv = np.array([[1.0, 0.2], [0.2, 0.8]])
    n = 4 + 2 * len(modes)
    a, b = np.zeros((n, n)), np.zeros((n, 2))
    a[0, 2] = a[1, 3] = 1.0
    b[2:4] = minv
    c = np.zeros((2, n))
    c[:, :2] = np.eye(2)
    quads = []
    for k, (w, z, phi) in enumerate(modes):
        i = 4 + 2 * k
        a[i, i + 1], a[i + 1, i], a[i + 1, i + 1] = 1.0, -w * w, -2 * z * w
        b[i + 1], c[:, i] = phi, phi
        quads.append(np.array([1.0, 2 * z * w, w * w]))
    den = np.polymul([1.0, 0.0, 0.0], np.polymul(*quads))
    nums = [
        [
            np.polyadd(
                minv[i, j] * np.polymul(*quads),
                sum(modes[k][2][i] * modes[k][2][j] * np.polymul([1.0, 0.0, 0.0], quads[1 - k]) for k in range(2)),
            )
            for j in range(2)
        ]
        for i in range(2)
    ]
    plant_tf = control.tf(nums, [[den, den], [den, den]])
    lead = _lead(1.0, 4.0)
    controller = control.tf(
        [[lead.num[0][0], [0.0]], [[0.0], lead.num[0][0]]], [[lead.den[0][0], [1.0]], [[1.0], lead.den[0][0]]]
    )
    cl_ss = ClosedLoop(control.ss(a, b, c, 0.0), controller, ts=1e-4)
    cl_tf = ClosedLoop(plant_tf, controller, ts=1e-4)  # no false "unstable" from hidden integrator copies
    for f in [0.5, 4.0, 50.0, 200.0, 900.0]:
        zz = np.exp(2j * np.pi * f * 1e-4)
        h_ss, h_tf = cl_ss.system(zz), cl_tf.system(zz)
        assert np.max(np.abs(h_tf - h_ss)) <= 1e-6 * np.max(np.abs(h_ss))


def test_minimal_part_keeps_the_transfer_function_and_removes_hidden_modes() -> None:
    from gpff.loop.realise import mimo_tf_to_ss

    # (0,0) = (s+2)/((s+1)(s+2)) cancels to 1/(s+1); row 0 is rank one: McMillan degree 1 + 1 + 3 = 5
    g = control.tf([[[1, 2], [1]], [[3], [1, 1, 5]]], [[[1, 3, 2], [1, 1]], [[1, 2], [1, 0.5, 4, 1]]])
    r = mimo_tf_to_ss(g)
    assert r.nstates == 5
    for w in np.logspace(-1, 2, 9):
        np.testing.assert_allclose(r(1j * w), g(1j * w), rtol=1e-12, atol=1e-14)


def _tf_response(g: control.TransferFunction, x: complex) -> np.ndarray:
    return np.array(
        [[np.polyval(g.num[i][j], x) / np.polyval(g.den[i][j], x) for j in range(g.ninputs)] for i in range(g.noutputs)]
    )


def test_minimal_realisation_keeps_stiff_and_tiny_dynamics() -> None:
    # entries spanning many decades (ω⁴ of fast modes; ts²/m of a discrete heavy mass) must not be cut
    from gpff.loop.realise import mimo_tf_to_ss

    w1, w2 = 2 * np.pi * 500, 2 * np.pi * 2000
    den = np.polymul(np.polymul([1, 0, 0], [1, 0.02 * w1, w1**2]), [1, 0.02 * w2, w2**2])
    stiff = control.tf([[[1e14], [1.0]], [[1.0], [2e14]]], [[den, den], [den, den]])
    r = mimo_tf_to_ss(stiff)
    assert r.nstates == 12  # McMillan degree: 6 poles, full-rank residues
    for w in np.geomspace(10.0, 2e4, 15):  # relative to the matrix: its entries span 14 decades
        h = _tf_response(stiff, 1j * w)
        assert np.max(np.abs(r(1j * w) - h)) <= 1e-6 * np.max(np.abs(h))
    for mass, ts in ((100.0, 1e-4), (1.0, 1e-5)):
        g = control.c2d(control.tf([1.0], [mass, 0, 0]), ts)
        heavy = control.tf(
            [[g.num[0][0], [0.0]], [[0.0], g.num[0][0]]], [[g.den[0][0], [1.0]], [[1.0], g.den[0][0]]], ts
        )
        r = mimo_tf_to_ss(heavy)
        assert r.nstates == 4
        for f in (1.0, 10.0, 100.0):
            z = np.exp(2j * np.pi * f * ts)
            np.testing.assert_allclose(r(z), _tf_response(heavy, z), rtol=1e-6, atol=0)  # z near 1: (z-1)² cancels


def test_continuous_tf_plant_frequency_response() -> None:
    """Continuous TFs are realised in state space, then sampled by ZOH."""
    s = control.tf("s")
    plant = 1 / (2.0 * s**2 + 5.0 * s)
    controller = 400.0 * (s / 20 + 1) / (s / 180 + 1)
    cl = ClosedLoop(plant, controller, ts=TS)
    gd, cd = control.sample_system(plant, TS, "zoh"), control.sample_system(controller, TS, "zoh")
    for f in [0.5, 10.0, 100.0]:
        zz = np.exp(2j * np.pi * f * TS)
        expected = closed_loop_frequency_response(np.atleast_2d(gd(zz)), np.atleast_2d(cd(zz)))
        np.testing.assert_allclose(cl.system(zz), expected, rtol=1e-8)


def test_poles_match_control_feedback(siso: ClosedLoop) -> None:
    expected = np.sort_complex(control.feedback(siso.plant, siso.controller).poles())
    np.testing.assert_allclose(np.sort_complex(siso.poles()), expected, atol=1e-9)
    assert np.all(np.diff(np.abs(siso.poles())) <= 1e-15)  # sorted by decreasing |z|


# ---------------------------------------------------------------------- pure mass, PD
def literal_mass_pd(m: float, kp: float, kd: float, r: np.ndarray, f: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Per-sample recursion of a ZOH mass and u = kp e + kd (e_k − e_{k−1})/ts + f: rows (e, y, u)."""
    pos = vel = e_prev = 0.0
    out = np.empty((3, r.size))
    for k in range(r.size):
        e = r[k] - (pos + v[k])
        u = kp * e + kd * (e - e_prev) / TS + f[k]
        out[:, k] = e, pos, u
        pos, vel, e_prev = pos + TS * vel + TS**2 / (2 * m) * u, vel + TS / m * u, e
    return out


MASS, KP, KD = 2.0, 2.0 * (2 * np.pi * 5) ** 2, 2 * 0.7 * (2 * np.pi * 5) * 2.0


@pytest.fixture(scope="module")
def mass_pd() -> ClosedLoop:
    plant = control.tf([1.0], [MASS, 0.0, 0.0])  # continuous TF: realised, then ZOH
    pd = control.tf([KP + KD / TS, -KD / TS], [1.0, 0.0], TS)  # kp + kd (1 − z⁻¹)/ts
    return ClosedLoop(plant, pd)


def test_mass_pd_matches_literal_recursion(mass_pd: ClosedLoop) -> None:
    rng = np.random.default_rng(5)
    n = 1500
    r, f, v = rng.standard_normal(n), rng.standard_normal(n), 1e-3 * rng.standard_normal(n)
    trial = mass_pd.simulate(r, f, v)
    expected = literal_mass_pd(MASS, KP, KD, r, f, v)
    for i, name in enumerate(["error", "output", "control"]):
        assert rel_err(getattr(trial, name), expected[i]) < 1e-10, name


def test_mass_pd_closed_forms(mass_pd: ClosedLoop) -> None:
    """Parabola r = a t²/2: e → m a / kp; with f = m a exactly, e ≡ 0. Constant force: y → f0/kp."""
    n, acc, f0 = 2000, 0.5, 3.0
    t = np.arange(n) * TS
    r = acc * t**2 / 2
    no_ff = mass_pd.simulate(r, np.zeros(n))
    assert math.isclose(no_ff.error[-1], MASS * acc / KP, rel_tol=1e-9)
    perfect = mass_pd.simulate(r, np.full(n, MASS * acc))
    assert np.max(np.abs(perfect.error)) < 1e-12 * np.max(r)
    np.testing.assert_allclose(perfect.output, r, rtol=0, atol=1e-12 * np.max(r))
    np.testing.assert_allclose(perfect.control, MASS * acc, rtol=1e-9)
    step = mass_pd.simulate(np.zeros(n), np.full(n, f0))
    assert math.isclose(step.output[-1], f0 / KP, rel_tol=1e-9)
    assert math.isclose(step.error[-1], -f0 / KP, rel_tol=1e-9)


# ---------------------------------------------------------------------- construction
def test_continuous_and_discrete_inputs_agree() -> None:
    gc, cc = modal_plant(), lead()
    gd, cd = control.sample_system(gc, TS, "zoh"), control.sample_system(cc, TS, "zoh")
    ref = ClosedLoop(gc, cc, ts=TS)
    for loop in [ClosedLoop(gd, cd), ClosedLoop(gd, cd, ts=TS), ClosedLoop(gc, cd), ClosedLoop(gd, cc)]:
        assert loop.ts == TS
        for x, y in zip((loop.A, loop.B, loop.C, loop.D), (ref.A, ref.B, ref.C, ref.D)):
            np.testing.assert_allclose(x, y, rtol=1e-13, atol=1e-13)
    unspecified = ClosedLoop(control.ss(gd.A, gd.B, gd.C, gd.D, True), cd)  # dt=True takes the other's dt
    np.testing.assert_allclose(unspecified.A, ref.A, rtol=1e-13, atol=1e-13)


def test_ts_required_and_dt_mismatch() -> None:
    gc, cc = modal_plant(), lead()
    with pytest.raises(ValueError, match="ts is required"):
        ClosedLoop(gc, cc)
    with pytest.raises(ValueError, match="ts is required"):
        ClosedLoop(control.ss(gc.A, gc.B, gc.C, gc.D, True), cc)
    gd = control.sample_system(gc, TS, "zoh")
    with pytest.raises(ValueError, match="sampling periods disagree"):
        ClosedLoop(gd, control.sample_system(cc, 2 * TS, "zoh"))
    with pytest.raises(ValueError, match="ts"):
        ClosedLoop(gd, cc, ts=2 * TS)
    with pytest.raises(ValueError, match="ts must be > 0"):
        ClosedLoop(gc, cc, ts=-1.0)


def test_unstable_loop_is_rejected() -> None:
    """ZOH double integrator with P control: z² + (k−2) z + 1 + k = 0 has |z|² = 1 + k > 1."""
    with pytest.raises(ValueError, match=r"unstable.*\|z\| = 1\.0.*Hz"):
        ClosedLoop(control.tf([1.0], [1.0, 0.0, 0.0]), control.tf([100.0], [1.0]), ts=TS)
    with pytest.raises(ValueError, match="unstable"):
        ClosedLoop(modal_plant(), lead(bandwidth_hz=20.0), ts=TS)  # a flexible mode goes unstable


def test_dimension_and_type_errors() -> None:
    with pytest.raises(ValueError, match="controller must be 2 × 2"):
        ClosedLoop(mimo_plant(), lead(), ts=TS)
    with pytest.raises(ValueError, match="plant must be square"):
        ClosedLoop(control.ss(np.zeros((1, 1)), np.ones((1, 2)), np.ones((1, 1)), np.zeros((1, 2))), lead(), ts=TS)
    with pytest.raises(TypeError, match="plant must be a control.StateSpace"):
        ClosedLoop(np.eye(1), lead(), ts=TS)
    with pytest.raises(ValueError, match="block_length"):
        ClosedLoop(modal_plant(), lead(), ts=TS, block_length=0)


def test_singular_algebraic_loop() -> None:
    plant = control.ss([[0.5]], [[1.0]], [[1.0]], [[1.0]], TS)
    controller = control.ss([[0.2]], [[1.0]], [[1.0]], [[-1.0]], TS)  # 1 + D_G D_C = 0
    with pytest.raises(ValueError, match="algebraic loop"):
        ClosedLoop(plant, controller)


# ---------------------------------------------------------------------- shapes, validation
def test_siso_shapes(siso: ClosedLoop) -> None:
    rng = np.random.default_rng(6)
    n = 300
    r, f = rng.standard_normal((2, n))
    a = siso.simulate(r, f)
    b = siso.simulate(r[:, None], f[:, None], np.zeros((n, 1)))
    for name in ["error", "output", "control", "feedforward", "reference"]:
        assert getattr(a, name).shape == (n,) and getattr(b, name).shape == (n,)
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.ts == TS and a.n_samples == n and a.time[-1] == pytest.approx((n - 1) * TS)
    for shape in [(n,), (n, 1), (n, 4), (n, 1, 4)]:
        assert siso.process_sensitivity(rng.standard_normal(shape)).shape == shape
        assert siso.sensitivity(rng.standard_normal(shape)).shape == shape


def test_mimo_shapes(mimo: ClosedLoop) -> None:
    rng = np.random.default_rng(7)
    n = 300
    trial = mimo.simulate(rng.standard_normal((n, 2)), rng.standard_normal((n, 2)))
    assert trial.error.shape == trial.control.shape == trial.output.shape == (n, 2)
    for shape in [(n, 2), (n, 2, 5)]:
        assert mimo.process_sensitivity(rng.standard_normal(shape)).shape == shape
    with pytest.raises(ValueError, match="signals must have shape"):
        mimo.process_sensitivity(rng.standard_normal((n, 3)))
    with pytest.raises(ValueError, match="reference must have shape"):
        mimo.simulate(rng.standard_normal(n), rng.standard_normal(n))


@pytest.mark.parametrize("which", ["siso", "mimo"])
def test_process_sensitivity_vectorised_equals_columnwise(which: str, request: pytest.FixtureRequest) -> None:
    cl: ClosedLoop = request.getfixturevalue(which)
    rng = np.random.default_rng(8)
    n, k = 1234, 6
    shape = (n, k) if cl.n_axes == 1 else (n, cl.n_axes, k)
    cols = rng.standard_normal(shape)
    together = cl.process_sensitivity(cols)
    for j in range(k):
        alone = cl.process_sensitivity(cols[..., j])
        np.testing.assert_allclose(together[..., j], alone, rtol=0, atol=1e-12 * np.max(np.abs(alone)))
    # linearity in the columns: SG(Ψ θ) = (SG Ψ) θ
    theta = rng.standard_normal(k)
    np.testing.assert_allclose(
        cl.process_sensitivity(cols @ theta), together @ theta, rtol=0, atol=1e-11 * np.max(np.abs(together))
    )


def test_input_validation(siso: ClosedLoop) -> None:
    n = 100
    good = np.zeros(n)
    bad = good.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="reference contains 1 NaN"):
        siso.simulate(bad, good)
    with pytest.raises(ValueError, match="feedforward contains"):
        siso.simulate(good, np.where(np.arange(n) == 5, np.inf, 0.0))
    with pytest.raises(ValueError, match="noise contains"):
        siso.simulate(good, good, bad)
    with pytest.raises(ValueError, match="feedforward has 99 samples but reference has 100"):
        siso.simulate(good, good[:-1])
    with pytest.raises(ValueError, match="noise has 101 samples"):
        siso.simulate(good, good, np.zeros(n + 1))
    with pytest.raises(ValueError, match="reference must have shape"):
        siso.simulate(np.zeros((n, 2)), np.zeros((n, 2)))
    with pytest.raises(ValueError, match="reference is empty"):
        siso.simulate(np.zeros(0), np.zeros(0))
    with pytest.raises(ValueError, match="signals contains"):
        siso.process_sensitivity(bad)
    with pytest.raises(ValueError, match="signals must have shape"):
        siso.process_sensitivity(np.zeros((n, 2, 3)))


def test_trial_is_immutable_and_checked(siso: ClosedLoop) -> None:
    trial = siso.simulate(np.ones(50), np.zeros(50))
    assert isinstance(trial, Trial)
    with pytest.raises(ValueError):
        trial.error[0] = 1.0  # read-only array
    with pytest.raises(AttributeError):
        trial.ts = 2.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="output has shape"):
        Trial(
            error=np.zeros(5),
            output=np.zeros(4),
            control=np.zeros(5),
            feedforward=np.zeros(5),
            reference=np.zeros(5),
            ts=TS,
        )
    with pytest.raises(ValueError, match="ts must be > 0"):
        Trial(
            error=np.zeros(5),
            output=np.zeros(5),
            control=np.zeros(5),
            feedforward=np.zeros(5),
            reference=np.zeros(5),
            ts=0.0,
        )


def test_lifted_cache_reused(siso: ClosedLoop) -> None:
    x = np.random.default_rng(9).standard_normal((777, 3))
    first = siso.process_sensitivity(x)
    cached = dict(siso._lifted)
    np.testing.assert_array_equal(siso.process_sensitivity(x), first)
    assert siso._lifted.keys() == cached.keys()
    assert all(siso._lifted[key] is cached[key] for key in cached)


def test_state_space_right_where_polynomials_fail() -> None:
    """docs/method.md 'Numerical facts': lfilter on the (b, a) of SG is wrong (here at ts = 0.2 ms, poles crowd z = 1);
    the state-space path agrees with forced_response."""
    cl = ClosedLoop(modal_plant(), lead(), ts=2e-4)
    sg = control.feedback(cl.plant, cl.controller)
    num, den = scipy.signal.ss2tf(sg.A, sg.B, sg.C, sg.D)
    u = np.random.default_rng(10).standard_normal(3000)
    exact = forced(sg, u[:, None])[:, 0]
    assert rel_err(cl.process_sensitivity(u), exact) < 1e-9
    assert rel_err(scipy.signal.lfilter(num[0], den, u), exact) > 1.0  # off by more than the signal itself


# ---------------------------------------------------------------------- messages a new user meets
def test_a_sign_flipped_controller_is_told_to_flip_the_sign_not_to_lower_the_gain() -> None:
    plant = control.tf([1.0], [0.157, 0.0, 0.0])
    with pytest.raises(ValueError, match="unstable") as info:
        ClosedLoop(plant, -lead(0.157, 4.0), ts=TS)
    text = str(info.value)
    assert "wrong sign" in text and "pass -controller" in text and "Lower the controller gain" not in text
    ClosedLoop(plant, lead(0.157, 4.0), ts=TS)  # the advice is right: the negated controller is stable
    # too much gain (complex poles outside the circle) still gets the gain advice
    with pytest.raises(ValueError, match="Lower the controller gain") as info:
        ClosedLoop(control.tf([1.0], [1.0, 0.0, 0.0]), control.tf([100.0], [1.0]), ts=TS)
    assert "sign" not in str(info.value)


def test_an_unstable_plant_the_controller_cannot_hold_is_not_blamed_on_the_sign_alone() -> None:
    # G = 1/(s − 10) with C = 1: s = 9 (z = e^{9 ts} > 1, real); −C gives s = 11, unstable too
    with pytest.raises(ValueError, match="check the controller's sign first") as info:
        ClosedLoop(control.tf([1.0], [1.0, -10.0]), control.tf([1.0], [1.0]), ts=TS)
    assert "unstable plant" in str(info.value) and "pass -controller" not in str(info.value)


def test_a_python_control_layout_signal_gets_a_transpose_hint() -> None:
    loop = ClosedLoop(modal_plant(), lead(), ts=TS)
    r = np.linspace(0.0, 1e-3, 40)
    with pytest.raises(ValueError, match=r"reference must have shape .*transpose it \(x\.T, shape \(40, 1\)\)"):
        loop.simulate(r[None, :], np.zeros(40))
    mimo = ClosedLoop(mimo_plant(), control.append(lead(), lead()), ts=TS)
    with pytest.raises(ValueError, match="transpose it"):
        mimo.simulate(np.zeros((2, 40)), np.zeros((40, 2)))


def test_ts_is_inferred_from_a_discrete_system_as_documented() -> None:
    gc, cc = modal_plant(), lead()
    cd = control.sample_system(cc, TS, "zoh")
    assert ClosedLoop(gc, cd).ts == TS  # continuous plant, discrete controller: no ts needed
    doc = " ".join(ClosedLoop.__doc__.split())
    assert "Required only when no system has a numeric ``dt``" in doc
    assert "Required if any system is continuous" not in doc


def test_trial_repr_is_compact() -> None:
    loop = ClosedLoop(modal_plant(), lead(), ts=TS)
    trial = loop.simulate(np.linspace(0.0, 1e-3, 500), np.zeros(500))
    text = repr(trial)
    assert "array(" not in text and len(text) < 200
    assert "n_samples=500" in text and f"{np.linalg.norm(trial.error):.3g} m" in text
