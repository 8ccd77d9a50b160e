"""The calibration validation on the noise-free twin, and the helpers behind the claims."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from sklearn.gaussian_process.kernels import RBF, ConstantKernel

from gpff.cases.cs2 import CS2Config
from gpff.cases.cs2.claims import converged_trial
from gpff.cases.cs2.validation import correlation, kmfc_validation, ripple_peak_to_peak, y_variation_ratio
from gpff.gp import ParameterModel
from gpff.machines.wirebonder import kmfc, kmfc_x


def _gp_of_true_acceleration(config: CS2Config) -> ParameterModel:
    """GPs fitted to θ_x,acc = m_X · K_nominal / K_x(x) on a fine line along y = 0 (noise free)."""
    par = config.twin
    x = np.linspace(-1.0, 1.0, 41) * par.half_range_x
    p = np.column_stack([x, np.zeros_like(x)])
    theta = np.tile([0.0, 1.0, 1.6, 3.0, -1e-8], (x.size, 1))
    theta[:, 0] = par.moving_mass_x * par.k_nominal_x / kmfc_x(p, par)
    kernel = ConstantKernel(0.01, "fixed") * RBF([0.004, 0.02], "fixed")
    return ParameterModel(kernel, mean="constant", noise_variance=1e-10, optimizer=None).fit(p, theta)


def test_calibration_validation_on_the_noise_free_twin():
    config = dataclasses.replace(CS2Config(), noise=False, calibration_segments=12)
    model = _gp_of_true_acceleration(config)
    kv = kmfc_validation(config, {config.default_design: model})
    # the calibration recovers the true constant (averaged over each segment's small motion)
    np.testing.assert_allclose(kv["kmfc_calibrated"], kv["kmfc_true"], rtol=5e-3)
    assert abs(kv["bias"]) < 2e-3
    assert kv["correlation"]["calibrated_vs_true"] > 0.999
    # θ_acc goes as 1/K: anti-correlated with the calibrated K, correlated with 1/K
    assert kv["correlation"]["gp_vs_calibrated"] < -0.99
    assert kv["correlation"]["gp_vs_inverse_true"] > 0.999
    np.testing.assert_allclose(kv["x"], np.asarray(kv["x_m"]) / config.twin.half_range_x)


def test_correlation_and_variation_ratio():
    rng = np.random.default_rng(0)
    a, b = rng.standard_normal(30), rng.standard_normal(30)
    assert correlation(a, b) == pytest.approx(np.corrcoef(a, b)[0, 1], rel=1e-12)
    assert correlation(3 * a + 2, a) == pytest.approx(1.0)
    x = np.linspace(-1, 1, 11)
    only_x = np.sin(3 * x)[:, None] * np.ones((1, 11))  # map[ix, iy] varying along x only
    assert y_variation_ratio(only_x) < 1e-12
    assert y_variation_ratio(only_x + 0.1 * np.cos(2 * x)[None, :]) == pytest.approx(
        np.std(0.1 * np.cos(2 * x)) / np.std(np.sin(3 * x)), rel=1e-9
    )
    assert np.isnan(correlation(np.ones(5), a[:5]))


def test_ripple_peak_to_peak_scales_the_centre_value_by_the_motor_constant():
    config = CS2Config()
    ptp = ripple_peak_to_peak(config, np.array([4.0, 1.0, 1.6, 3.0, -1e-8]))
    k = kmfc(config.twin.to_physical(config.candidates_normalised), config.twin)
    k0 = kmfc(np.zeros(2), config.twin)
    assert ptp[0] == pytest.approx(4.0 * (np.max(k0[0] / k[:, 0]) - np.min(k0[0] / k[:, 0])))
    assert ptp[4] == pytest.approx(1e-8 * (np.max(k0[1] / k[:, 1]) - np.min(k0[1] / k[:, 1])))


def test_converged_trial():
    assert converged_trial(np.array([10.0, 2.0, 1.1, 0.9, 1.0]), 1.0, 0.25) == 3
    assert converged_trial(np.array([1.0, 1.0]), 1.0, 0.25) == 1
    assert converged_trial(np.array([1.0, 2.0]), 1.0, 0.25) == 3  # the last trial outside: not converged
