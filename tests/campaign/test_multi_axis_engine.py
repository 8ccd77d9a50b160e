"""A two-axis campaign's reference, ILC update and store, each against an independent computation."""

from __future__ import annotations

import math

import multi_axis_toy as toy
import numpy as np
import pytest

from gpff.campaign.config import parse_config
from gpff.campaign.engine import Campaign
from gpff.campaign.store import Store
from gpff.trajectory import fifth_order, fourth_order


@pytest.fixture
def toy_kind():
    toy.register()
    try:
        yield
    finally:
        toy.unregister()


def _campaign(tmp_path, text: str, name: str = "c") -> Campaign:
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return Campaign.init(tmp_path / name, path)


def _padded(signal: np.ndarray, n: int, value: float) -> np.ndarray:
    return np.concatenate([signal, np.full(n - signal.size, value)])


@pytest.mark.parametrize("kind", ["fourth_order", "fifth_order"])
def test_reference_is_the_per_axis_profiles_held_at_their_end(tmp_path, toy_kind, kind):
    text = toy.config_text().replace("ts = 2e-3", "ts = 2e-3\nsettle_time = 0.0305")
    if kind == "fifth_order":
        text = text.replace('kind = "fourth_order"', 'kind = "fifth_order"\ncmax = [2e3, 1e3]')
    with _campaign(tmp_path, text) as campaign:
        r, psi = campaign.reference_signal, campaign.psi
    bounds = [(0.5e-3, 1e-3, 1e-2, 0.25, 20.0), (0.3e-3, 1e-3, 2e-2, 0.25, 20.0)]
    if kind == "fifth_order":
        profiles = [fifth_order(*b, c, 2e-3) for b, c in zip(bounds, (2e3, 1e3))]
    else:
        profiles = [fourth_order(*b, 2e-3) for b in bounds]
    lengths = [p.position.size for p in profiles]
    assert lengths[0] != lengths[1]  # the axes' moves differ in length
    n = max(lengths) + math.ceil(0.0305 / 2e-3)  # the longest move plus settle_time
    expected_r = np.column_stack([_padded(p.position, n, p.distance) for p in profiles])
    assert r.shape == (n, 2)
    np.testing.assert_allclose(r, expected_r, rtol=0, atol=1e-15)
    # Ψ: x acceleration on axis 0, y acceleration and velocity on axis 1, zero elsewhere
    assert psi.shape == (n, 2, 3)
    np.testing.assert_allclose(psi[:, 0, 0], _padded(profiles[0].acceleration, n, 0.0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(psi[:, 1, 1], _padded(profiles[1].acceleration, n, 0.0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(psi[:, 1, 2], _padded(profiles[1].velocity, n, 0.0), rtol=0, atol=1e-15)
    assert not np.any(psi[:, 1, 0]) and not np.any(psi[:, 0, 1:])


def _literal_update(theta, error, jpsi, psi, we, wf):
    """argmin_θ we‖e + J θ_j − J θ‖² + wf‖Ψ θ‖², axes stacked one after the other (not sample-interleaved)."""
    j = np.vstack([jpsi[:, a, :] for a in range(jpsi.shape[1])])
    p = np.vstack([psi[:, a, :] for a in range(psi.shape[1])])
    e = np.concatenate([error[:, a] for a in range(error.shape[1])])
    a = np.vstack([math.sqrt(we) * j, math.sqrt(wf) * p])
    b = np.concatenate([math.sqrt(we) * (e + j @ theta), np.zeros(p.shape[0])])
    return np.linalg.lstsq(a, b, rcond=None)[0]


def test_ilc_update_of_two_axes_is_the_stacked_least_squares_solution(tmp_path, toy_kind):
    text = toy.config_text().replace("[ilc]\ntrials = 2", "[ilc]\ntrials = 3\nwf = 1e-11\nwe = 2.0")
    with _campaign(tmp_path, text) as campaign:
        machine = campaign.machine()
        jpsi, psi = campaign.jpsi, campaign.psi
        assert jpsi.shape == psi.shape == (campaign.reference_signal.shape[0], 2, 3)
        for _ in range(2):  # the second update starts from θ_1 ≠ 0
            plan = campaign.next_trial()
            assert plan.feedforward.shape == plan.reference.shape == campaign.reference_signal.shape
            np.testing.assert_array_equal(plan.feedforward, psi @ plan.theta_before)
            error = machine.run_trial(plan.position, plan.reference, plan.feedforward).error
            rec = campaign.record(plan, error)
            expected = _literal_update(plan.theta_before, error, jpsi, psi, 2.0, 1e-11)
            np.testing.assert_allclose(rec.theta_after, expected, rtol=1e-8, atol=0)
            assert rec.error_2norm == pytest.approx(math.sqrt(float(np.sum(error**2))), rel=1e-12)
            assert rec.error_peak == float(np.max(np.abs(error)))
        # the learned masses approach the toy's at the first position, the centre
        assert rec.theta_after[:2] == pytest.approx(toy.true_masses([0.0, 0.0]), rel=0.05)


def test_store_round_trips_two_axis_signals(tmp_path, toy_kind, gpff):
    recorded = []
    with _campaign(tmp_path, toy.config_text()) as campaign:
        campaign.run(campaign.machine(), progress=lambda plan, rec: recorded.append(rec))
        n = campaign.reference_signal.shape[0]
    assert len(recorded) == 3 * 2
    store = Store.open(tmp_path / "c", readonly=True)
    try:
        stored = store.trials()
    finally:
        store.close()
    assert len(stored) == len(recorded)
    for a, b in zip(stored, recorded):
        assert a.error.shape == a.feedforward.shape == (n, 2)
        np.testing.assert_array_equal(a.error, b.error)
        np.testing.assert_array_equal(a.feedforward, b.feedforward)
        np.testing.assert_array_equal(a.theta_after, b.theta_after)
        assert (a.error_2norm, a.error_peak) == (b.error_2norm, b.error_peak)
    rc, out, err = gpff("campaign", "check", tmp_path / "c")
    assert rc == 0, out + err


def test_a_measured_error_of_the_wrong_shape_is_refused(tmp_path, toy_kind):
    from gpff.campaign.engine import CampaignError

    with _campaign(tmp_path, toy.config_text()) as campaign:
        plan = campaign.next_trial()
        n = plan.reference.shape[0]
        with pytest.raises(CampaignError, match=rf"shape \({n},\)"):
            campaign.record(plan, np.zeros(n))
        with pytest.raises(CampaignError, match="samples"):
            campaign.record(plan, np.zeros((n - 1, 2)))
        assert campaign.store.trial_count() == 0


def test_a_mass_model_with_one_mass_gets_it_on_every_axis(tmp_path, toy_kind):
    one = toy.config_text().replace("mass = [2.0, 1.0]", "mass = 1.5")
    two = toy.config_text().replace("mass = [2.0, 1.0]", "mass = [1.5, 1.5]")
    assert parse_config(one).reference.n_axes == 2
    with _campaign(tmp_path, one, "one") as a, _campaign(tmp_path, two, "two") as b:
        np.testing.assert_array_equal(a.jpsi, b.jpsi)
