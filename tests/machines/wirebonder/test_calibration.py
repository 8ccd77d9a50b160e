"""The traditional motor-force-constant calibration recovers the twin's true constant."""

from __future__ import annotations

import numpy as np
import pytest

from gpff.machines.wirebonder import WirebonderTwin, calibrate_motor_constant


@pytest.mark.parametrize("axis", ["x", "y"])
def test_calibration_recovers_the_true_constant_on_a_noise_free_twin(axis):
    twin = WirebonderTwin(noise=False)
    cal = calibrate_motor_constant(twin, axis=axis, segments=16, other=0.004)
    k_true = twin.kmfc(cal.positions)[:, 0 if axis == "x" else 1]
    corr = np.corrcoef(k_true, cal.k_estimate)[0, 1]
    bias = np.mean(cal.k_estimate - k_true) / cal.k_nominal
    print(f"\n{axis}: noise-free calibration: correlation {corr:.5f}, bias {100 * bias:+.3f} % of K_nominal")
    assert corr >= 0.99
    assert abs(bias) < 0.01
    assert cal.positions.shape == (16, 2)
    assert np.all(cal.positions[:, 1 if axis == "x" else 0] == 0.004)


def test_calibration_with_noise_is_reported():
    twin = WirebonderTwin(seed=2)
    cal = calibrate_motor_constant(twin, axis="x", segments=16)
    k_true = twin.kmfc(cal.positions)[:, 0]
    corr = np.corrcoef(k_true, cal.k_estimate)[0, 1]
    bias = np.mean(cal.k_estimate - k_true) / cal.k_nominal
    print(f"\nx: calibration with noise and disturbances: correlation {corr:.5f}, bias {100 * bias:+.3f} %")
    assert corr >= 0.95


def test_calibration_bad_input():
    twin = WirebonderTwin(noise=False)
    with pytest.raises(ValueError, match="axis"):
        calibrate_motor_constant(twin, axis="z")
    with pytest.raises(ValueError, match="half a segment"):
        calibrate_motor_constant(twin, segments=40, distance=1e-3)
    with pytest.raises(ValueError, match="segments"):
        calibrate_motor_constant(twin, segments=1)
