"""PositionDependentFeedforward: frozen and along-trajectory evaluation, uncertainty, bad input.

The CS1 test: for a long move, θ evaluated along the trajectory beats every frozen evaluation against
the feedforward of the true position-dependent model. 'True' here is the quasi-static oracle
f*(t) = θ*(p(t))ᵀ Ψ(r)(t), with θ*(p) = argmin_θ ‖S(p) r₀ − S(p)G(p) Ψ(r₀) θ‖ the optimum of the basis for
CS1's own task r₀ on the beam's frozen loop at p (computed exactly at 201 positions, interpolated by a cubic
spline). It is what a perfect model of θ(p) gives when the position drifts slowly compared to the loop's
dynamics; a time-varying simulation stitched from frozen loops would not be exact either, so the
comparison is made on f, not on the servo error.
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
from gpff.trajectory import fourth_order


@pytest.fixture(scope="module")
def cs1():
    """CS1's set-up, the exact optimum θ*(p) at 201 positions (spline) and a GP fitted on it at 9 positions."""
    setup = Setup(CS1Config())

    def optimum(p: float) -> np.ndarray:
        loop = setup.loop(p)
        return np.linalg.lstsq(loop.process_sensitivity(setup.psi), loop.sensitivity(setup.reference), rcond=None)[0]

    fine = np.linspace(-0.25, 0.25, 201)
    spline = scipy.interpolate.CubicSpline(fine, np.array([optimum(p) for p in fine]), axis=0)
    train = np.linspace(-0.25, 0.25, 9)
    kernels = [
        ReflectiveSymmetric(skk.ConstantKernel(1e-6) * skk.RBF(0.2)),
        ReflectiveSymmetric(skk.ConstantKernel(1e-9) * skk.RBF(0.08)),
    ]
    model = ParameterModel(kernels, mean=["constant", "zero"], noise_variance=[1e-12, 1e-18], optimizer=None)
    model.fit(train[:, None], spline(train))
    ff = PositionDependentFeedforward(model, setup.basis, domain=[[-0.25, 0.25]], ts=setup.config.ts)
    return setup, spline, ff


def test_along_trajectory_beats_frozen_for_a_long_move(cs1):
    setup, spline, ff = cs1
    move = fourth_order(0.4, 0.5, 5.0, 200.0, 2e4, setup.config.ts)  # 0.4 m across the beam, from −0.2 m
    start = -0.2
    psi = setup.basis.matrix(move, ts=setup.config.ts)  # (N, 2)
    p = start + move.position
    truth = np.einsum("nl,nl->n", psi, spline(p))
    along = ff.along_trajectory(move, [start])
    err_along = np.linalg.norm(along - truth)
    for at in ("start", "middle", "end"):
        err_frozen = np.linalg.norm(ff.signal(move, [start], at=at) - truth)
        assert err_along < 0.1 * err_frozen, (at, err_along, err_frozen)
        print(f"frozen at {at}: |f - f*| = {err_frozen:.3g} N")
    assert err_along < 0.02 * np.linalg.norm(truth)
    print(f"long move: |f_along - f*| = {err_along:.3g} N, |f*| = {np.linalg.norm(truth):.3g} N")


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
