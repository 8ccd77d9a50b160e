"""CS2's learning through the campaign engine equals the direct loop, and its stores are kept and resumed.

The oracle is :func:`gpff.cases.cs2.training.learn`, which runs ILCBF, the GP fits and the MI steps
itself: on a noise-free twin (so that both see the same trials) the engine's campaign must make the
same decisions and learn the same estimates, bit for bit.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gpff.campaign.engine import Campaign
from gpff.cases.cs2.campaigns import campaign_config, learn_campaign
from gpff.cases.cs2.training import learn

FIELDS = ("positions_m", "estimates", "theta", "error_2norm", "gains", "deltas")


@pytest.fixture(scope="module")
def quiet_config(small_config):
    return dataclasses.replace(small_config, noise=False)


@pytest.mark.parametrize("driver", ["joint", "y_acceleration"])
def test_the_campaign_makes_the_direct_loops_decisions(quiet_config, driver, tmp_path):
    direct = learn(quiet_config, driver)
    engine = learn_campaign(quiet_config, driver, tmp_path / driver)
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(engine, name), getattr(direct, name), err_msg=name)
    assert engine.decision_hyperparameters == direct.decision_hyperparameters
    assert len(engine.positions_m) == quiet_config.n_positions and engine.parameters == direct.parameters


def test_the_stores_are_campaigns_that_resume(small_config, tmp_path):
    where = tmp_path / "joint"
    first = learn_campaign(small_config, "joint", where)
    with Campaign.open(where) as c:
        assert c.finished and c.config == campaign_config(small_config, "joint")
        assert c.config.machine.kind == "wirebonder" and c.config.reference.n_axes == 2
    again = learn_campaign(small_config, "joint", where)  # resumed: nothing left to learn
    assert again.timings_s["trials"] == 0.0
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(again, name), getattr(first, name), err_msg=name)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="not a campaign written by gpff cs2"):
        learn_campaign(small_config, "joint", tmp_path / "other")
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"
