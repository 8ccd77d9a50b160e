"""CS2's configuration: the article's defaults, and every bad value refused with the field named."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from gpff.cases.cs2 import DEFAULT_TEST_POSITIONS, CS2Config
from gpff.cases.cs2.training import domain_section
from gpff.machines.wirebonder import WirebonderParams


def test_defaults_are_the_articles_setup():
    c = CS2Config()
    assert (c.n_trials, c.data_trials, c.n_positions, c.start) == (20, (13, 20), 15, (0.0, 0.0))
    assert (c.motion.distance_x, c.motion.distance_y) == (0.0075, 0.0213)
    assert c.candidates_normalised.shape == (41 * 41, 2)
    assert len(c.test_positions) == 6 and c.eval_trials == 5
    np.testing.assert_allclose(c.test_positions_m[0], [0.63 * 0.025, -0.37 * 0.02])
    json.dumps(c.describe())  # plain data


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"n_trials": 0}, "n_trials"),
        ({"n_trials": 2.5}, "n_trials"),
        ({"data_trials": (13, 21)}, "data_trials"),
        ({"data_trials": (0, 5)}, "data_trials"),
        ({"n_positions": 0}, "n_positions"),
        ({"grid_points": 2}, "grid_points"),
        ({"n_positions": 10, "grid_points": 3}, "n_positions"),
        ({"start": (1.2, 0.0)}, "start"),
        ({"start": (0.0, float("nan"))}, "start"),
        ({"test_positions": ((0.3, -1.01),)}, "test_positions"),
        ({"test_positions": ()}, "test_positions"),
        ({"test_positions": ((0.5, 0.5),)}, "test_positions"),  # on the candidate grid: could be trained
        ({"default_design": "x_acceleration"}, "default_design"),
        ({"gp_mean": "linear"}, "gp_mean"),
        ({"prior_length_scale": (0.25, -1.0)}, "prior_length_scale"),
        ({"prior_signal_std": (1.0, 1.0)}, "prior_signal_std"),
        ({"prior_noise_std": (1.0, 1.0, 1.0, 1.0, 0.0)}, "prior_noise_std"),
        ({"eval_trials": 0}, "eval_trials"),
        ({"calibration_segments": 1}, "calibration_segments"),
        ({"seed": -1}, "seed"),
        ({"noise": "yes"}, "noise"),
        ({"basis_time_shift": -1e-4}, "basis_time_shift"),
        ({"twin": "default"}, "twin"),
    ],
)
def test_bad_values_are_refused_naming_the_field(change, field):
    with pytest.raises(ValueError, match=rf"CS2Config\.{field}"):
        dataclasses.replace(CS2Config(), **change)


@pytest.mark.parametrize(
    ("change", "field"),
    [({"magnet_pitch_x": 0.0}, "magnet_pitch_x"), ({"ripple_y": (0.7, 0.3)}, "ripple_y")],
)
def test_the_twins_bad_values_are_refused_naming_the_field(change, field):
    with pytest.raises(ValueError, match=field):
        CS2Config(twin=WirebonderParams(**change))


def test_default_test_positions_are_off_every_usual_grid():
    for n in (11, 21, 41, 81):
        grid = np.linspace(-1.0, 1.0, n)
        for p in DEFAULT_TEST_POSITIONS:
            assert not (np.any(np.isclose(grid, p[0])) and np.any(np.isclose(grid, p[1])))


def test_the_candidate_grid_is_the_campaign_domain():
    from gpff.campaign.factory import candidate_grid

    c = CS2Config()
    grid = candidate_grid(domain_section(c))
    np.testing.assert_allclose(grid, c.twin.to_physical(c.candidates_normalised), rtol=0, atol=1e-15)
