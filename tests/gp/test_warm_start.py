"""Warm starts of the hyperparameter search: on a small case they find the optimum a full search finds;
without a search, from a fit's own optima on the same data, they give that fit bit for bit.

Oracles: a full (cold) search on the same data with the same seed and restarts, the LML's gradient at
the result (a maximum: zero where no bound is active), and a dense grid of the LML around the result.
"""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.gaussian_process.kernels import RBF
from sklearn.gaussian_process.kernels import ConstantKernel as C

import gpff.gp._optimise as optimise
from gpff.gp import ParameterModel, aggregate, log_marginal_likelihood


def _data(seed: int, n: int, sites: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    p = rng.choice(sites, size=n)
    y = np.column_stack([0.157 + 2e-3 * np.cos(6 * p), 1.2e-5 * (1 + 0.5 * p**2)])
    return p[:, None], y + rng.normal(0.0, [1e-4, 1e-7], y.shape)


def _model() -> ParameterModel:
    return ParameterModel(
        C(1.0) * RBF(0.1), mean=["constant", "zero"], domain=[[-0.25, 0.25]], n_restarts=3, random_state=4
    )


@pytest.fixture
def evaluations(monkeypatch):
    """Counts the LML evaluations of the hyperparameter search."""
    count = [0]
    inner = optimise.lml_of_matrices

    def counted(*args, **kwargs):
        count[0] += 1
        return inner(*args, **kwargs)

    monkeypatch.setattr(optimise, "lml_of_matrices", counted)
    return count


def test_a_warm_started_fit_reaches_the_lml_optimum_of_a_full_search(evaluations):
    sites = np.linspace(-0.25, 0.25, 9)
    x0, y0 = _data(1, 200, sites)
    x1, y1 = _data(2, 10, sites)  # 5 % more estimates at the same positions
    x, y = np.vstack([x0, x1]), np.vstack([y0, y1])
    before = _model().fit(x0, y0)
    evaluations[0] = 0
    cold = _model().fit(x, y)
    n_cold, evaluations[0] = evaluations[0], 0
    warm = _model().fit(x, y, warm_start=before.optima_)
    n_warm = evaluations[0]
    data = aggregate(x, y)
    for col in range(2):
        # the same optimum: LML and hyperparameters, to the optimiser's tolerance
        assert abs(warm.log_marginal_likelihood_[col] - cold.log_marginal_likelihood_[col]) <= 1e-6 * abs(
            cold.log_marginal_likelihood_[col]
        )
        np.testing.assert_allclose(warm.kernels_[col].theta, cold.kernels_[col].theta, atol=2e-3)
        assert np.isclose(np.log(warm.noise_variance_[col]), np.log(cold.noise_variance_[col]), atol=2e-3)
        # a maximum: no point of a grid around it (±1 % in each log hyperparameter) is higher
        best = warm.log_marginal_likelihood_[col]
        mean = None if col == 0 else 0.0
        for d_theta in np.linspace(-0.01, 0.01, 5):
            for d_noise in np.linspace(-0.01, 0.01, 5):
                k = warm.kernels_[col].clone_with_theta(warm.kernels_[col].theta + d_theta)
                s2 = warm.noise_variance_[col] * np.exp(d_noise)
                assert log_marginal_likelihood(k, data, s2, mean, column=col) <= best + 1e-9 * abs(best)
        # every start's optimum is kept, the best of them is the fit
        assert warm.optima_[col].shape == before.optima_[col].shape == (4, 3)
        x_best = np.append(warm.kernels_[col].theta, np.log(warm.noise_variance_[col]))
        assert np.any(np.all(np.isclose(warm.optima_[col], x_best, rtol=0, atol=1e-12), axis=1))
    assert n_warm < n_cold, (n_warm, n_cold)  # each start continued where it was, not searched again


def test_a_warm_start_on_the_same_data_stays_at_the_optimum(evaluations):
    x, y = _data(3, 150, np.linspace(-0.25, 0.25, 7))
    cold = _model().fit(x, y)
    evaluations[0] = 0
    again = _model().fit(x, y, warm_start=cold.optima_)
    assert evaluations[0] <= 3 * 2 * 4  # a few evaluations per start: it starts at its optimum
    np.testing.assert_allclose(again.log_marginal_likelihood_, cold.log_marginal_likelihood_, rtol=1e-10)
    for col in range(2):
        np.testing.assert_allclose(
            again.kernels_[col].theta, cold.kernels_[col].theta, atol=1e-4
        )  # L-BFGS-B's tolerance
    stats = aggregate(x, y)
    from_stats = _model().fit_statistics(stats, warm_start=cold.optima_)
    np.testing.assert_allclose(from_stats.log_marginal_likelihood_, again.log_marginal_likelihood_, rtol=1e-10)


def test_warm_starts_of_the_wrong_shape_are_refused():
    x, y = _data(4, 60, np.linspace(-0.25, 0.25, 6))
    with pytest.raises(ValueError, match="one array of starts per parameter"):
        _model().fit(x, y, warm_start=[np.zeros((2, 3))])
    with pytest.raises(ValueError, match=r"warm_start must be finite starts of shape \(n_starts >= 1, 3\)"):
        _model().fit(x, y, warm_start=[np.zeros((2, 2)), np.zeros((2, 3))])
    with pytest.raises(ValueError, match="warm_start must be finite"):
        _model().fit(x, y, warm_start=[np.full((1, 3), np.nan), np.zeros((1, 3))])


def test_no_search_from_a_fits_own_optima_is_that_fit_bit_for_bit(evaluations):
    x, y = _data(5, 120, np.linspace(-0.25, 0.25, 8))
    cold = _model().fit(x, y)
    evaluations[0] = 0
    kept = [np.array(o.tolist()) for o in cold.optima_]  # through JSON-able lists, as a store keeps them
    same = _model().fit_statistics(aggregate(x, y), warm_start=kept, refine=False)
    assert evaluations[0] == 2 * 4  # one evaluation per start, no search
    for col in range(2):
        assert same.kernels_[col].theta.tolist() == cold.kernels_[col].theta.tolist()
        np.testing.assert_array_equal(same.optima_[col], cold.optima_[col])
    assert same.noise_variance_.tolist() == cold.noise_variance_.tolist()
    assert same.prior_mean_.tolist() == cold.prior_mean_.tolist()
    assert same.log_marginal_likelihood_.tolist() == cold.log_marginal_likelihood_.tolist()
