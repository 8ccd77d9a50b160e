"""Fixtures of the CS2 tests: one reduced run of the study, shared by the study and report tests."""

from __future__ import annotations

import dataclasses

import pytest

from gpff.cases.cs2 import CS2Config

#: A reduced CS2: 4 positions per design, 6 trials, an 11 × 11 grid, 3 test positions, 2 repeats.
SMALL = dict(
    n_positions=4,
    n_trials=6,
    data_trials=(4, 6),
    grid_points=11,
    eval_trials=2,
    calibration_segments=6,
    test_positions=((0.63, -0.37), (-0.71, 0.52), (-0.17, 0.31)),
)


@pytest.fixture(scope="session")
def small_config() -> CS2Config:
    return dataclasses.replace(CS2Config(), **SMALL)


@pytest.fixture(scope="session")
def small_result(small_config):
    """``run_cs2`` of the reduced study (one job); do not modify it."""
    from gpff.cases.cs2 import run_cs2

    return run_cs2(small_config, jobs=1)
