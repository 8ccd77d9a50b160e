"""Fitted models for the export tests (imported by them; the fixture is in conftest.py): every kernel type a campaign configuration accepts, and a few more.

Hyperparameters are fixed (``optimizer=None``: fast and deterministic); the data are seeded, with
repeated estimates at some positions so that the training counts differ from 1.
"""

from __future__ import annotations

import numpy as np
from sklearn.gaussian_process import kernels as skk

from gpff.basis import Basis, Term
from gpff.feedforward import PositionDependentFeedforward
from gpff.gp import ParameterModel
from gpff.kernels import ReflectiveSymmetric

DOMAIN_2D = [[-0.25, 0.25], [-0.1, 0.3]]

#: Spec tables of the campaign configuration, one per kernel type (and variants), for 2-D positions.
SPECS_2D: dict[str, dict] = {
    "rbf_ard": {"type": "rbf", "length_scale": [0.1, 0.2], "variance": 2.0},
    "matern_0.5": {"type": "matern", "nu": 0.5, "length_scale": 0.15, "variance": 1.0},
    "matern_1.5": {"type": "matern", "nu": 1.5, "length_scale": [0.2, 0.1]},
    "matern_2.5": {"type": "matern", "nu": 2.5, "length_scale": 0.2, "variance": 3.0},
    # ExpSineSquared of the Euclidean distance is positive definite in 1-D only: on one axis
    "periodic": {
        "type": "on_axes",
        "axes": [1],
        "base": {"type": "periodic", "length_scale": 1.2, "periodicity": 0.13, "variance": 0.5},
    },
    "reflective": {
        "type": "reflective",
        "axes": [0],
        "center": 0.02,
        "base": {"type": "rbf", "length_scale": [0.1, 0.3], "variance": 1.0},
    },
    "reflective_normalized_2axes": {
        "type": "reflective",
        "axes": [0, 1],
        "center": [0.0, 0.1],
        "normalized": True,
        "base": {"type": "matern", "nu": 2.5, "length_scale": 0.2},
    },
    "folded": {"type": "folded", "axes": [1], "center": 0.05, "base": {"type": "rbf", "length_scale": 0.2}},
    "on_axes_product": {
        "type": "product",
        "factors": [
            {"type": "on_axes", "axes": [0], "base": {"type": "periodic", "length_scale": 1.0, "periodicity": 0.1}},
            {"type": "rbf", "length_scale": [0.3, 0.3], "variance": 0.7},
        ],
    },
    "sum_of_three": {
        "type": "sum",
        "terms": [
            {"type": "rbf", "length_scale": 0.3, "variance": 1.0},
            {"type": "on_axes", "axes": [1], "base": {"type": "matern", "nu": 1.5, "length_scale": 0.1}},
            {"type": "folded", "axes": [0], "center": 0.0, "base": {"type": "rbf", "length_scale": 0.05}},
        ],
    },
}


def extra_kernels() -> dict[str, skk.Kernel]:
    """Kernels outside the configuration's spec types that the JSON registry knows (and export covers)."""
    return {
        "rational_quadratic": skk.RationalQuadratic(length_scale=0.2, alpha=1.5),
        "exponentiation": skk.Exponentiation(skk.RBF(0.3) + skk.ConstantKernel(0.2), 2.0),
        # a non-stationary base: eq. (35) is symmetrised (the four-term form)
        "reflective_dot": ReflectiveSymmetric(skk.DotProduct(sigma_0=0.3), axes=(1,), center=0.1, normalized=True),
    }


def data_2d(n: int = 15, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """n distinct positions in DOMAIN_2D, three of them measured twice more; two columns of estimates."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array(DOMAIN_2D).T
    X = lo + (hi - lo) * rng.uniform(size=(n, 2))
    X = np.vstack([X, X[:3], X[:3]])
    Y = np.column_stack([1.0 + 0.3 * np.sin(9 * X[:, 0]) * X[:, 1], 0.2 * np.cos(7 * X[:, 1]) + X[:, 0]])
    return X, Y + 0.01 * rng.standard_normal(Y.shape)


def fitted(kernels: list[skk.Kernel], mean: list | str = "zero", seed: int = 0) -> ParameterModel:
    """Two-parameter model on :func:`data_2d` with fixed hyperparameters."""
    X, Y = data_2d(seed=seed)
    return ParameterModel(kernels, mean=mean, noise_variance=[1e-4, 2e-4], optimizer=None).fit(X, Y)


def feedforward_2d(model: ParameterModel) -> PositionDependentFeedforward:
    """A two-axis feedforward on ``model``: x acceleration, and sign(velocity) of y (Coulomb, eq. 37)."""
    basis = Basis((Term(2, axis=0), Term(1, "sign", axis=1)), n_axes=2)
    return PositionDependentFeedforward(model, basis, domain=DOMAIN_2D, ts=1e-3, campaign_id="0123abcd" * 4)
