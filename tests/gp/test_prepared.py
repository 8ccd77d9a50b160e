"""The search's kernel evaluator against scikit-learn's own ``__call__(X, eval_gradient=True)``, the oracle."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.gaussian_process import kernels as skk

from gpff.gp._data import aggregate
from gpff.gp._likelihood import lml_of_matrices, log_marginal_likelihood
from gpff.gp._prepared import prepare
from gpff.kernels import FoldedKernel, OnAxes, ReflectiveSymmetric


def _agree(kernel: skk.Kernel, X: np.ndarray, theta: np.ndarray) -> None:
    K, G = kernel.clone_with_theta(theta)(X, eval_gradient=True)
    K2, G2 = prepare(kernel, X)(theta)
    assert K2.shape == K.shape and G2.shape == G.shape
    scale = max(np.abs(K).max(), 1e-300)
    np.testing.assert_allclose(K2, K, rtol=0, atol=1e-12 * scale)
    if G.size:  # NaN where scikit-learn has NaN (a power below 1 of a zero entry)
        scale = max(float(np.nanmax(np.abs(G), initial=0.0)), 1e-300)
        np.testing.assert_allclose(G2, G, rtol=0, atol=1e-12 * scale)


LEAVES = [
    skk.RBF(0.3),
    skk.RBF([0.3, 0.7]),
    skk.Matern(0.4, nu=0.5),
    skk.Matern([0.4, 0.9], nu=1.5),
    skk.Matern(0.4, nu=2.5),
    skk.Matern([0.2, 0.5], nu=np.inf),
    skk.Matern(0.4, nu=3.1),  # no closed form: its own __call__
    skk.ExpSineSquared(0.8, 0.5),
    skk.RationalQuadratic(0.3, 2.0),
    skk.DotProduct(0.5),
    skk.ConstantKernel(2.0),
    skk.WhiteKernel(0.1),
]


@pytest.mark.parametrize("kernel", LEAVES, ids=repr)
def test_every_leaf_kernel_matches_scikit_learn(kernel: skk.Kernel) -> None:
    rng = np.random.default_rng(1)
    X = rng.uniform(-1.0, 1.0, (15, 2))
    X[3] = X[7]  # a repeated position: r = 0 off the diagonal
    _agree(kernel, X, kernel.theta + rng.normal(0.0, 0.3, kernel.n_dims))


def test_fixed_hyperparameters_have_no_gradient_column() -> None:
    kernel = skk.ConstantKernel(2.0, "fixed") * skk.RBF(0.3, "fixed") + skk.ExpSineSquared(
        0.8, 0.5, periodicity_bounds="fixed"
    )
    X = np.random.default_rng(2).uniform(-1.0, 1.0, (9, 1))
    assert kernel.n_dims == 1
    _agree(kernel, X, kernel.theta + 0.2)


def _leaf(draw: st.DrawFn, d: int) -> skk.Kernel:
    ell = draw(st.floats(0.1, 2.0))
    kind = draw(st.sampled_from(["rbf", "rbf-ard", "matern", "periodic", "rq", "dot", "constant", "white"]))
    if kind == "rbf":
        return skk.RBF(ell)
    if kind == "rbf-ard":
        return skk.RBF([ell] * d)
    if kind == "matern":
        return skk.Matern(ell, nu=draw(st.sampled_from([0.5, 1.5, 2.5, math.inf])))
    if kind == "periodic":
        return skk.ExpSineSquared(ell, draw(st.floats(0.2, 2.0)))
    if kind == "rq":
        return skk.RationalQuadratic(ell, draw(st.floats(0.5, 3.0)))
    if kind == "dot":
        return skk.DotProduct(ell)
    if kind == "constant":
        return skk.ConstantKernel(ell)
    return skk.WhiteKernel(ell / 10)


@st.composite
def kernels(draw: st.DrawFn, depth: int = 2, d: int = 2) -> skk.Kernel:
    if depth == 0:
        return _leaf(draw, d)
    kind = draw(st.sampled_from(["leaf", "sum", "product", "power", "reflective", "folded", "on_axes"]))
    inner = kernels(depth - 1, d)
    if kind == "leaf":
        return _leaf(draw, d)
    if kind == "sum":
        return draw(inner) + draw(inner)
    if kind == "product":
        return draw(inner) * draw(inner)
    if kind == "power":
        return skk.Exponentiation(draw(inner), draw(st.sampled_from([0.5, 2.0, 3.0])))
    axes = draw(st.sampled_from([[0], [1], [0, 1]] if d == 2 else [[0]]))
    if kind == "on_axes":
        return OnAxes(draw(kernels(depth - 1, len(axes))), axes=axes)
    center = draw(st.floats(-0.5, 0.5))
    if kind == "folded":
        return FoldedKernel(draw(inner), axes=axes, center=center)
    return ReflectiveSymmetric(draw(inner), axes=axes, center=center, normalized=draw(st.booleans()))


@settings(max_examples=150, deadline=None)
@given(kernel=kernels(), seed=st.integers(0, 2**32 - 1))
def test_any_composition_matches_scikit_learn(kernel: skk.Kernel, seed: int) -> None:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.0, 1.0, (8, 2))
    with warnings.catch_warnings():
        # a power below 1 of a kernel with zero or negative entries: NaN (or inf) in both evaluations
        warnings.simplefilter("ignore", RuntimeWarning)
        if not np.all(np.isfinite(kernel(X))):
            return
        _agree(kernel, X, kernel.theta + rng.normal(0.0, 0.2, kernel.n_dims))


def test_the_likelihood_of_the_matrices_is_the_kernels() -> None:
    rng = np.random.default_rng(3)
    x = rng.uniform(-1.0, 1.0, (16, 1))
    x[12:] = x[:4]  # repeated positions
    y = np.sin(3 * x) + rng.normal(0.0, 0.1, x.shape)
    data = aggregate(x, y)
    kernel = ReflectiveSymmetric(skk.ConstantKernel(1.3) * skk.RBF(0.4), normalized=True)
    for mean in (0.0, None):
        lml, grad = log_marginal_likelihood(kernel, data, 0.01, mean, eval_gradient=True)
        lml2, grad2 = lml_of_matrices(*prepare(kernel, data.positions)(kernel.theta), data, 0.01, mean, 0)
        assert lml2 == pytest.approx(lml, rel=1e-13)
        np.testing.assert_allclose(grad2, grad, rtol=0, atol=1e-12 * np.abs(grad).max())  # rounding of Σ terms
        assert lml_of_matrices(kernel(data.positions), None, data, 0.01, mean, 0) == lml


def test_a_length_scale_of_the_wrong_size_is_scikit_learns_error():
    X = np.random.default_rng(4).uniform(-1.0, 1.0, (4, 1))
    kernel = skk.RBF([0.5, 2.0])  # two length scales for one input column
    with pytest.raises(ValueError, match="same number of dimensions"):
        prepare(kernel, X)(kernel.theta)
