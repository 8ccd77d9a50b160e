"""The CS2 design decisions against a literal evaluation of the (summed) mutual-information criterion."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gpff.campaign.factory import candidate_grid
from gpff.cases.cs2 import CS2Config
from gpff.cases.cs2.training import decide, domain_section, parameter_model, position_seed


def _literal_gain(cov: np.ndarray, selected: list[int], p: int) -> float:
    """½ ln σ²(p | A) / σ²(p | P̄ \\ (A ∪ {p})), each by a direct solve (eq. 23–27 as printed)."""

    def conditional(s: list[int]) -> float:
        if not s:
            return float(cov[p, p])
        k = cov[np.ix_(s, s)]
        c = cov[p, s]
        return float(cov[p, p] - c @ np.linalg.solve(k, c))

    rest = [i for i in range(cov.shape[0]) if i != p and i not in selected]
    return 0.5 * np.log(conditional(selected) / conditional(rest))


@pytest.mark.parametrize("driver", ["joint", "y_acceleration"])
def test_decision_is_the_argmax_of_the_literal_summed_criterion(driver):
    config = dataclasses.replace(CS2Config(), grid_points=5, test_positions=((0.63, -0.37),), min_positions_to_fit=9)
    cand = candidate_grid(domain_section(config))
    rng = np.random.default_rng(3)
    measured = cand[[12, 0, 18]]  # three positions with 4 estimates each, prior hyperparameters (fit from 9 on)
    x = np.repeat(measured, 4, axis=0)
    y = np.array([4.1, 1.0, 1.6, 3.0, -1e-8]) * (1 + 0.01 * rng.standard_normal((x.shape[0], 5)))
    index, gain, deltas, used = decide(config, driver, cand, x, y)
    assert used["optimized"] is False
    model = parameter_model(config, x, y)
    params = {"joint": (0, 2), "y_acceleration": (2,)}[driver]
    covs = []
    for l in params:
        k = model.kernels_[l](cand)
        noise = float(model.noise_variance_[l])
        assert noise >= 1e-6 * np.max(np.diag(k))  # above the designs' noise floor: their Σ is this one
        covs.append(k + noise * np.eye(cand.shape[0]))
    selected = [12, 0, 18]
    literal = np.full(cand.shape[0], -np.inf)
    for p in range(cand.shape[0]):
        if p not in selected:
            literal[p] = sum(_literal_gain(c, selected, p) for c in covs)
    assert index == int(np.argmax(literal))
    assert gain == pytest.approx(literal[index], rel=1e-8)
    free = np.isfinite(literal)
    np.testing.assert_allclose(0.5 * np.log(deltas[free]), literal[free], rtol=1e-7, atol=1e-10)
    assert np.all(np.isnan(deltas[selected]))


def test_position_seed_is_a_pure_function_of_seed_position_and_purpose():
    a = position_seed(0, (0.5, -0.25), 0)
    assert a == position_seed(0, np.array([0.5, -0.25]), 0)
    others = {position_seed(1, (0.5, -0.25), 0), position_seed(0, (-0.5, -0.25), 0), position_seed(0, (0.5, 0.25), 0)}
    others |= {position_seed(0, (0.5, -0.25), 1), position_seed(0, (0.25, -0.5), 0)}
    assert a not in others and len(others) == 5
