"""PositionDependentFeedforward: frozen and along-trajectory evaluation, uncertainty along a trajectory, bad input.

The CS1 test's oracle is the true position-dependent loop of a long move: CS1's beam under its own
feedback with the sensor at p(t) = p0 + r(t) at every sample -- the beam's dynamics and actuation do not
depend on p, only the output row C(p) does (:func:`gpff.machines.beam_moving.moving_sensor_loop`, itself
checked against CS1's frozen loops and a closed form in tests/machines/test_beam_moving.py). The
feedforward of the move -- θ evaluated along the trajectory, or frozen at the move's start, middle or
end -- drives that loop from rest, and the servo errors (2-norm and peak over the move) are compared.
θ(p) is a GP fitted on the exact optimum θ*(p) = argmin_θ ‖S(p) r₀ − S(p)G(p) Ψ(r₀) θ‖ of the basis for
CS1's own task r₀ on the frozen loop at p, at 9 positions. Two references are simulated too: the
feedforward the exact optimum gives along the move, Ψ(r)(t) θ*(p(t)) (θ* at 101 positions, cubic
spline), which the GP's must match, and the best constant θ for this move on the time-varying loop (least
squares), which no frozen evaluation can beat.

The joint posterior draws along a trajectory are checked against the exact joint posterior covariance
of the GPs at the positions of the path, and their spread against the predicted std (seeded; tolerances
from the number of draws).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.interpolate
from sklearn.gaussian_process import kernels as skk

from gpff.basis import Basis, Term
from gpff.cases.cs1.config import CS1Config
from gpff.cases.cs1.setup import Setup
from gpff.feedforward import PositionDependentFeedforward
from gpff.gp import ParameterModel
from gpff.kernels import ReflectiveSymmetric
from gpff.machines.beam_moving import moving_sensor_loop
from gpff.trajectory import fourth_order

TS = 1e-3
#: The long move: 0.4 m across the beam from −0.2 m, accelerating over its first half and braking over the
#: second (peak speed 0.41 m/s, the 2 m/s bound is not reached), 1.94 s.
LONG_MOVE = (0.4, 2.0, 0.5, 20.0, 100.0)
START = -0.2


def cs1_feedforward(time_shift: float):
    """CS1's set-up (basis time shift in s), θ*(p) at 101 positions (spline) and a GP fitted on it at 9 positions."""
    setup = Setup(CS1Config(basis_time_shift=time_shift))

    def optimum(p: float) -> np.ndarray:
        loop = setup.loop(p)
        return np.linalg.lstsq(loop.process_sensitivity(setup.psi), loop.sensitivity(setup.reference), rcond=None)[0]

    fine = np.linspace(-0.25, 0.25, 101)
    spline = scipy.interpolate.CubicSpline(fine, np.array([optimum(p) for p in fine]), axis=0)
    train = np.linspace(-0.25, 0.25, 9)
    kernels = [
        ReflectiveSymmetric(skk.ConstantKernel(1e-6) * skk.RBF(0.2)),
        ReflectiveSymmetric(skk.ConstantKernel(1e-9) * skk.RBF(0.08)),
    ]
    model = ParameterModel(kernels, mean=["constant", "zero"], noise_variance=[1e-12, 1e-18], optimizer=None)
    model.fit(train[:, None], np.array([optimum(p) for p in train]))
    ff = PositionDependentFeedforward(model, setup.basis, domain=[[-0.25, 0.25]], ts=setup.config.ts)
    return setup, spline, ff


@pytest.fixture(scope="module")
def cs1():
    """The article's basis [r̈, r⁗] (no time shift)."""
    return cs1_feedforward(0.0)


@pytest.fixture(scope="module")
def cs1_shifted():
    """The basis evaluated half a sample ahead (CS1's option basis_time_shift = ts/2, docs/method.md), which
    removes the zero-order-hold lag that neither evaluation of θ can fix."""
    return cs1_feedforward(0.5 * TS)


@pytest.mark.parametrize(
    ("which", "vs_frozen", "vs_constant"),
    [("cs1", 0.6, 0.7), ("cs1_shifted", 0.35, 0.4)],
)
def test_along_trajectory_beats_frozen_on_the_time_varying_loop_of_a_long_move(
    request: pytest.FixtureRequest, which: str, vs_frozen: float, vs_constant: float
) -> None:
    setup, spline, ff = request.getfixturevalue(which)
    move = fourth_order(*LONG_MOVE, TS)
    r = np.asarray(move.position)
    path = ff.path(move, [START])  # p(t) = −0.2 m + r(t)
    assert path[0, 0] == START and abs(path[-1, 0] - 0.2) < 1e-12
    loop = moving_sensor_loop(setup.config.beam, path, TS)

    def servo(f: np.ndarray) -> tuple[float, float]:
        e = loop.simulate(r, f).error
        return float(np.linalg.norm(e)), float(np.max(np.abs(e)))

    along = servo(ff.along_trajectory(move, [START]))
    frozen = {at: servo(ff.signal(move, [START], at=at)) for at in ("start", "middle", "end")}
    psi = setup.basis.matrix(move, ts=TS)
    exact = servo(np.einsum("nl,nl->n", psi, spline(path[:, 0])))
    theta = np.linalg.lstsq(loop.process_sensitivity(psi), loop.sensitivity(r), rcond=None)[0]
    constant = servo(psi @ theta)
    feedback = servo(np.zeros_like(r))
    print(f"\n{which}: servo error 2-norm / peak, m")
    for name, (two, peak) in [("along", along), *frozen.items(), ("θ*(p(t))", exact), ("best θ", constant)]:
        print(f"  {name:>9}: {two:.3g} / {peak:.3g}")
    for at, (two, peak) in frozen.items():
        assert along[0] < vs_frozen * two and along[1] < vs_frozen * peak, (at, along, two, peak)
    assert along[0] < vs_constant * constant[0], (along, constant)  # no constant θ does as well
    assert abs(along[0] / exact[0] - 1.0) < 0.05  # the GP's θ(p) is as good as the exact optimum here
    assert along[0] < 0.01 * feedback[0]


def test_frozen_signal_is_the_basis_feedforward_at_that_position(cs1):
    setup, _, ff = cs1
    move = setup.profile
    for at, where in (("start", 0.1), ("end", 0.1 + 0.5e-3), ("middle", 0.1 + 0.25e-3), (np.array([-0.2]), -0.2)):
        theta = ff.model.predict([[where]])
        expected = setup.basis.feedforward(theta, move, ts=setup.config.ts)
        np.testing.assert_allclose(ff.signal(move, [0.1], at=at), expected, rtol=1e-12, atol=1e-18)
    # a move that does not move: the trajectory evaluation is the frozen one
    still = np.zeros(50)
    np.testing.assert_allclose(ff.along_trajectory(still, [0.05]), ff.signal(still, [0.05]), atol=0.0)


def test_band_and_samples(cs1):
    setup, _, ff = cs1
    move = setup.profile
    band = ff.bounds(move, [0.13], k=2.0)
    mean, std = ff.model.predict([[0.13]], return_std=True)
    np.testing.assert_allclose(band.theta, mean[0]) and np.testing.assert_allclose(band.theta_std, std[0])
    psi = setup.basis.matrix(move, ts=setup.config.ts)
    np.testing.assert_allclose(band.upper, psi @ (mean[0] + 2 * std[0]), rtol=1e-12)
    np.testing.assert_allclose(band.lower, psi @ (mean[0] - 2 * std[0]), rtol=1e-12)
    zero = ff.bounds(move, [0.13], k=0.0)
    np.testing.assert_array_equal(zero.lower, zero.upper)
    draws = ff.samples(move, [0.13], 4000, np.random.default_rng(5))
    assert draws.shape == (4000, psi.shape[0])
    peak = int(np.argmax(band.std))
    assert abs(np.std(draws[:, peak]) / band.std[peak] - 1.0) < 0.05  # 4000 draws: ±1.1 % (1σ)
    assert abs(np.mean(draws[:, peak]) - band.mean[peak]) < 0.05 * band.std[peak]
    np.testing.assert_array_equal(ff.samples(move, [0.13], 3, 9), ff.samples(move, [0.13], 3, 9))
    f, s = ff.along_trajectory(move, [0.13], return_std=True)
    assert f.shape == s.shape == (psi.shape[0],) and np.all(s >= 0)


def test_bad_input_is_refused(cs1):
    setup, _, ff = cs1
    move = setup.profile
    with pytest.raises(ValueError, match="outside the domain"):
        ff.signal(move, [0.3])
    with pytest.raises(ValueError, match="outside the domain"):  # the move runs past the end
        ff.along_trajectory(fourth_order(0.4, 0.5, 5.0, 200.0, 2e4, 1e-3), [0.0])
    with pytest.raises(ValueError, match="differs from the sampling time"):
        ff.signal(np.zeros(20), [0.0], ts=2e-3)
    with pytest.raises(ValueError, match="does not match the profile's sampling time"):
        ff.signal(fourth_order(1e-3, 1e-3, 1e-2, 0.25, 20.0, 2e-3), [0.0])
    with pytest.raises(ValueError, match="at must be"):
        ff.signal(move, [0.0], at="begin")
    with pytest.raises(ValueError, match="not finite|finite"):
        ff.signal(np.array([0.0, np.nan, 0.0]), [0.0])
    with pytest.raises(ValueError, match="coordinate"):
        ff.signal(move, [0.0, 0.1])
    with pytest.raises(ValueError, match="columns"):
        PositionDependentFeedforward(ff.model, Basis.derivatives([2]))


def test_reference_axes_move_the_mapped_position_axes():
    """Two reference axes, a 2-D domain: reference axis 0 moves position axis 1 and axis 1 none."""
    X = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5]])
    Y = np.column_stack([1 + X[:, 0], 2 + X[:, 1]])
    model = ParameterModel(skk.ConstantKernel(1.0) * skk.RBF(0.5), noise_variance=1e-6, optimizer=None).fit(X, Y)
    basis = Basis((Term(2, axis=0), Term(2, axis=1)), n_axes=2)
    ff = PositionDependentFeedforward(model, basis, domain=[[0, 1], [0, 1]], ts=0.01, position_axes=(1, None))
    r = np.column_stack([np.linspace(0, 0.5, 30), np.linspace(0, 0.9, 30)])
    P = ff.path(r, [0.2, 0.1])
    np.testing.assert_allclose(P[:, 0], 0.2)
    np.testing.assert_allclose(P[:, 1], 0.1 + r[:, 0])
    np.testing.assert_allclose(ff.frozen_position(r, [0.2, 0.1], "end"), [0.2, 0.6])
    f = ff.along_trajectory(r, [0.2, 0.1])
    psi = basis.matrix(r, ts=0.01)  # (N, 2, 2)
    np.testing.assert_allclose(f, np.einsum("nal,nl->na", psi, model.predict(P)), rtol=1e-12, atol=1e-12)
    kmfc = PositionDependentFeedforward(
        model, basis, domain=[[0, 1], [0, 1]], ts=0.01, k_mfc=lambda p: np.stack([1 + p[..., 0], 2 + 0 * p[..., 0]], -1)
    )
    np.testing.assert_allclose(kmfc.signal(r, [0.2, 0.1]), ff.signal(r, [0.2, 0.1]) * [1.2, 2.0], rtol=1e-12)
    with pytest.raises(ValueError, match="position_axes"):
        PositionDependentFeedforward(model, basis, position_axes=(0, 0))
    # the joint covariance of both force channels along the path: Σ_l Ψ[t,a,l] cov_l(P_t, P_s) Ψ[s,b,l]
    F = ff.covariance_factor(r, [0.2, 0.1], at="along")
    _, cov = model.predict(P, return_cov=True)
    exact = np.einsum("tal,lts,sbl->tasb", psi, cov, psi)
    implied = np.einsum("taj,sbj->tasb", F, F)
    assert F.shape[:2] == (30, 2) and np.max(np.abs(implied - exact)) < 1e-9 * np.max(np.abs(exact))
    draws = ff.samples(r, [0.2, 0.1], 5, 0, at="along")
    assert draws.shape == (5, 30, 2)


# ---------------------------------------------------------------------- uncertainty along a trajectory
def s_curve(distance: float, n: int) -> np.ndarray:
    """A sampled rest-to-rest move of ``distance`` m in n samples (raised cosine), (n,) m."""
    return 0.5 * distance * (1.0 - np.cos(np.pi * np.arange(n) / (n - 1)))


def test_signal_and_band_along_the_trajectory(cs1):
    _, _, ff = cs1
    move = fourth_order(*LONG_MOVE, TS)
    along, std = ff.along_trajectory(move, [START], return_std=True)
    np.testing.assert_array_equal(ff.signal(move, [START], at="along"), along)
    band = ff.bounds(move, [START], k=2.0, at="along")
    P = ff.path(move, [START])
    mean, sd = ff.model.predict(P, return_std=True)
    psi = ff.basis.matrix(move, ts=TS)
    np.testing.assert_array_equal(band.position, P)
    np.testing.assert_allclose(band.theta, mean)
    np.testing.assert_allclose(band.theta_std, sd)
    np.testing.assert_allclose(band.mean, along, rtol=1e-12)
    np.testing.assert_allclose(band.std, std, rtol=1e-12)
    np.testing.assert_allclose(band.upper, np.einsum("nl,nl->n", psi, mean + 2 * sd), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(band.lower, np.einsum("nl,nl->n", psi, mean - 2 * sd), rtol=1e-12, atol=1e-15)
    with pytest.raises(ValueError, match="no frozen position"):
        ff.frozen_position(move, [START], "along")


def test_joint_draw_along_the_path_is_the_exact_joint_posterior(cs1):
    """cov(f) = F Fᵀ against diag(Ψ_l) Σ_l(P, P) diag(Ψ_l) from the GP's joint covariance at every p(t)."""
    _, _, ff = cs1
    r = s_curve(0.2, 200)  # 200 distinct positions from −0.2 m to 0 m
    there_and_back = np.concatenate([r, r[::-1]])  # revisits each: 400 samples, the same 200 positions
    for move, n_columns in ((r, 2 * 200), (there_and_back, 2 * 200)):
        P = ff.path(move, [START])
        psi = ff.basis.matrix(move, ts=TS)
        _, cov = ff.model.predict(P, return_cov=True)
        exact = sum(psi[:, l, None] * cov[l] * psi[None, :, l] for l in range(ff.n_parameters))
        scale = np.max(np.diag(exact))
        F = ff.covariance_factor(move, [START], at="along")  # 200 <= 256 positions: the exact joint draw
        assert F.shape[0] == len(move) and F.shape[1] <= n_columns
        assert np.max(np.abs(F @ F.T - exact)) < 1e-9 * scale
        knots = 24 * len(move) // 200  # every 8.7 mm of arc length (ℓ = 80 mm): interpolated
        coarse = ff.covariance_factor(move, [START], at="along", max_positions=knots)
        assert coarse.shape[1] <= 2 * knots
        assert np.max(np.abs(coarse @ coarse.T - exact)) < 3e-4 * scale  # measured 3e-5
        # the pointwise std is exact also between knots (the interpolated rows are scaled to it)
        band = ff.bounds(move, [START], at="along")
        np.testing.assert_allclose(np.sqrt(np.sum(coarse**2, axis=1)), band.std, rtol=1e-10, atol=1e-12 * scale**0.5)
    # sixteen strokes there and back: knots every 0.2 m × 32 / 24 of arc length, far apart against ℓ = 80 mm;
    # the interpolated covariance is coarse there, but the pointwise std stays exact
    strokes = np.concatenate([r, r[::-1]] * 16)
    F16 = ff.covariance_factor(strokes, [START], at="along", max_positions=24)
    np.testing.assert_allclose(np.sqrt(np.sum(F16**2, axis=1)), ff.bounds(strokes, [START], at="along").std, rtol=1e-10)
    # frozen: one column per parameter, the pointwise std of the band
    Ff = ff.covariance_factor(r, [START], at="middle")
    np.testing.assert_allclose(np.sqrt(np.sum(Ff**2, axis=1)), ff.bounds(r, [START], at="middle").std, rtol=1e-12)


def test_samples_along_the_trajectory_spread_as_predicted(cs1):
    _, _, ff = cs1
    move = fourth_order(*LONG_MOVE, TS)
    n = 4000
    draws = ff.samples(move, [START], n, np.random.default_rng(11), at="along")
    assert draws.shape == (n, len(move.position))
    band = ff.bounds(move, [START], at="along")
    F = ff.covariance_factor(move, [START], at="along")  # 1939 positions: 256 knots, interpolated
    predicted = np.sqrt(np.sum(F**2, axis=1))
    np.testing.assert_allclose(predicted, band.std, rtol=2e-3, atol=1e-3 * band.std.max())
    busy = band.std > 0.2 * band.std.max()
    tol = 5.0 / np.sqrt(2 * n)  # 5σ of a sample std from n draws (±1.1 % per σ)
    ratio = np.std(draws[:, busy], axis=0) / band.std[busy]
    assert np.all(np.abs(ratio - 1.0) < tol), (ratio.min(), ratio.max())
    assert np.all(np.abs(np.mean(draws[:, busy], axis=0) - band.mean[busy]) < 5 * band.std[busy] / np.sqrt(n))
    # jointly: the covariance of two samples far apart on the path, against F Fᵀ
    i, j = np.flatnonzero(busy)[[0, -1]]
    c = np.cov(draws[:, i], draws[:, j])[0, 1]
    c_pred = float(F[i] @ F[j])
    se = np.sqrt((band.std[i] ** 2 * band.std[j] ** 2 + c_pred**2) / n)
    assert abs(c - c_pred) < 5 * se, (c, c_pred, se)
    assert abs(c_pred) > 10 * se  # the draws are correlated along the path, not independent per sample
    np.testing.assert_array_equal(
        ff.samples(move, [START], 3, 9, at="along"), ff.samples(move, [START], 3, 9, at="along")
    )


def test_samples_along_need_a_joint_covariance(cs1, tmp_path):
    from gpff.export import load_json, write_json

    _, _, ff = cs1
    exported = load_json(write_json(ff, tmp_path / "model.json"))

    class PointwiseOnly:  # a model with mean and std only (no return_cov)
        n_parameters_, n_features_in_ = exported.n_parameters_, exported.n_features_in_

        def predict(self, positions, return_std=False):
            return exported.predict(positions, return_std=return_std)

    pointwise = PositionDependentFeedforward(PointwiseOnly(), ff.basis, domain=ff.domain, ts=ff.ts)
    r = s_curve(0.1, 50)
    pointwise.samples(r, [START], 2, 0)  # frozen samples need the pointwise std only
    with pytest.raises(ValueError, match="joint posterior covariance"):
        pointwise.samples(r, [START], 2, 0, at="along")
    assert exported.feedforward().samples(r, [START], 2, 0, at="along").shape == (2, r.size)
    with pytest.raises(ValueError, match="max_positions"):
        ff.samples(r, [START], 2, 0, at="along", max_positions=1)
