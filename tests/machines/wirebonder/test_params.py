"""WirebonderParams validation, the position scale and the motor force constants' physics."""

from __future__ import annotations

import numpy as np
import pytest

from gpff.machines.wirebonder import (
    WirebonderParams,
    kmfc,
    kmfc_ratio,
    kmfc_x,
    kmfc_y,
    to_normalised,
    to_physical,
)

PAR = WirebonderParams()


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"magnet_pitch_x": 0.0}, "magnet_pitch_x"),
        ({"magnet_pitch_y": -0.01}, "magnet_pitch_y"),
        ({"ripple_x": (1.0, 0.0)}, "ripple_x"),
        ({"ripple_y": (0.6, 0.5)}, "ripple_y"),
        ({"ripple_x": (-0.01, 0.0)}, "ripple_x"),
        ({"mass_x": 0.0}, "mass_x"),
        ({"mass_head": -1.0}, "mass_head"),
        ({"coulomb_x": -0.1}, "coulomb_x"),
        ({"viscous_y": float("nan")}, "viscous_y"),
        ({"ts": 0.0}, "ts"),
        ({"noise_std": -1e-9}, "noise_std"),
        ({"bandwidth_x": 1500.0}, "bandwidth_x"),
        ({"bandwidth_z": -1.0}, "bandwidth_z"),
        ({"lead_ratio": 1.0}, "lead_ratio"),
        ({"head_coupling": 0.8}, "head_coupling"),
        ({"disturbance_band": (20.0, 2.0)}, "disturbance_band"),
        ({"ripple_phase_x": (1.0, 2.0, 3.0)}, "ripple_phase_x"),
        ({"skew_y": True}, "skew_y"),
    ],
)
def test_bad_parameters_name_the_field(change, field):
    with pytest.raises(ValueError, match=field):
        PAR.replace(**change)


def test_unknown_field_is_refused():
    with pytest.raises(ValueError, match="unknown WirebonderParams field"):
        PAR.replace(pitch=0.03)


def test_position_scale_round_trip_and_range():
    p = np.array([[0.5, -1.0], [1.0, 0.25]])
    phys = to_physical(p)
    np.testing.assert_allclose(phys, p * [0.025, 0.020], rtol=0, atol=0)
    np.testing.assert_allclose(to_normalised(phys), p, rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="outside"):
        to_physical([1.01, 0.0])
    with pytest.raises(ValueError, match="outside the stroke"):
        to_normalised([0.0, 0.0201])
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        to_physical([0.1, 0.2, 0.3])


def test_ripple_period_is_the_magnet_pitch():
    x = np.linspace(-0.025, 0.025, 257)
    p = np.stack([x, np.full_like(x, 0.004)], axis=1)
    shifted = p + [PAR.magnet_pitch_x, 0.0]
    np.testing.assert_allclose(kmfc_x(shifted), kmfc_x(p), rtol=1e-13)
    # not periodic with a shorter shift, e.g. half the pitch (the fundamental flips sign)
    assert np.max(np.abs(kmfc_x(p + [PAR.magnet_pitch_x / 2, 0]) - kmfc_x(p))) > 0.05 * PAR.k_nominal_x
    # the spectrum over one period: fundamental and second harmonic with the documented amplitudes
    period = np.linspace(0.0, PAR.magnet_pitch_x, 512, endpoint=False)
    k = kmfc_x(np.stack([period, np.zeros_like(period)], axis=1)) / PAR.k_nominal_x
    spectrum = np.abs(np.fft.rfft(k)) / 512
    np.testing.assert_allclose(spectrum[0], 1.0, atol=1e-12)
    np.testing.assert_allclose(2 * spectrum[1:3], PAR.ripple_x, atol=1e-12)
    assert np.max(spectrum[3:]) < 1e-12
    # y: along y the period is the y pitch, at any x
    y = np.linspace(-0.02, 0.02, 101)
    q = np.stack([np.full_like(y, 0.013), y], axis=1)
    np.testing.assert_allclose(kmfc_y(q + [0, PAR.magnet_pitch_y]), kmfc_y(q), rtol=1e-13)


def test_x_motor_depends_on_x_only_and_y_motor_noticeably_on_x():
    grid = np.stack(np.meshgrid(np.linspace(-0.025, 0.025, 21), np.linspace(-0.02, 0.02, 17), indexing="ij"), -1)
    kx, ky = kmfc_x(grid), kmfc_y(grid)
    assert np.ptp(kx, axis=1).max() == 0.0  # along y at fixed x
    assert np.ptp(kx) > 0.05 * PAR.k_nominal_x
    along_x = np.ptp(ky, axis=0)  # at fixed y, over x
    assert along_x.min() > 0.02 * PAR.k_nominal_y
    np.testing.assert_allclose(kmfc(grid)[..., 1], ky)
    np.testing.assert_allclose(kmfc_ratio(grid), kmfc(grid) / PAR.k_nominal)
    # smooth: a centred difference matches the analytic slope of the x ripple
    x0, h = 0.0031, 1e-7
    k0 = 2 * np.pi / PAR.magnet_pitch_x
    a, ph = PAR.ripple_x, PAR.ripple_phase_x
    slope = -PAR.k_nominal_x * (a[0] * k0 * np.sin(k0 * x0 + ph[0]) + 2 * a[1] * k0 * np.sin(2 * k0 * x0 + ph[1]))
    numeric = (kmfc_x([x0 + h, 0.0]) - kmfc_x([x0 - h, 0.0])) / (2 * h)
    np.testing.assert_allclose(numeric, slope, rtol=1e-6)


def test_defaults_are_documented_values():
    assert PAR.ts == 1e-4
    assert PAR.moving_mass_x == pytest.approx(4.1)
    assert PAR.moving_mass_y == pytest.approx(1.6)
    # one to two ripple periods over each axis' stroke
    assert 1.0 <= 2 * PAR.half_range_x / PAR.magnet_pitch_x <= 2.0
    assert 1.0 <= 2 * PAR.half_range_y / PAR.magnet_pitch_y <= 2.0
