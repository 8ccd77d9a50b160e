"""Continuous learning at scale: row keys and per-position statistics of the store (schema 4).

Oracles: the statistics are recomputed from the stored rows by a plain per-row loop (Python floats) and
by gpff.gp.aggregate (two-pass); the likelihood from the stored statistics is compared with a literal
dense evaluation on every row and with scikit-learn's GaussianProcessRegressor on every row.
"""

from __future__ import annotations

import math
import sqlite3
from fractions import Fraction

import numpy as np
import pytest
import scipy.stats
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, WhiteKernel
from sklearn.gaussian_process.kernels import ConstantKernel as C

import gpff.campaign.engine as engine
from gpff import __version__
from gpff.campaign import factory, refit
from gpff.campaign.blobs import encode_array
from gpff.campaign.check import check_campaign
from gpff.campaign.engine import Campaign, CampaignError, repeated_measurements
from gpff.campaign.status import STATUS_FORMAT, compute_status
from gpff.campaign.store import STORE_NAME, Store, StoreError
from gpff.campaign.store_stats import row_key
from gpff.gp import ParameterModel, aggregate, log_marginal_likelihood


def _loop_statistics(store: Store) -> dict[tuple[float, ...], tuple[int, list[float], list[float], list, list]]:
    """Per position: count, Σθ, Σ(θ−mean)², min, max of the GP data, in exact rational arithmetic
    (fractions.Fraction) rounded once to float: the oracle of the store's exact sums."""
    rows: dict[tuple[float, ...], list[list[Fraction]]] = {}
    raw: dict[tuple[float, ...], list[list[float]]] = {}
    for e in store.estimates():
        key = tuple(float(v) + 0.0 for v in e.position)
        rows.setdefault(key, []).append([Fraction(float(v)) for v in e.theta])
        raw.setdefault(key, []).append([float(v) for v in e.theta])
    out = {}
    for key, values in rows.items():
        n = len(values)
        sums = [sum(col, Fraction(0)) for col in zip(*values)]
        m2 = [sum(((v - s / n) ** 2 for v in col), Fraction(0)) for col, s in zip(zip(*values), sums)]
        cols = list(zip(*raw[key]))
        out[key] = (n, [float(s) for s in sums], [float(m) for m in m2], [min(c) for c in cols], [max(c) for c in cols])
    return out


def _assert_statistics_are_the_rows(campaign: Campaign) -> None:
    store = campaign.store
    stats = store.position_statistics()
    expected = _loop_statistics(store)
    assert stats is not None and len(expected) == stats.positions.shape[0]
    for i, p in enumerate(stats.positions):
        n, s, m2, lo, hi = expected[tuple(p.tolist())]
        assert stats.counts[i] == n
        for got, want in (
            (stats.sums[i], s),
            (stats.sum_squares[i], m2),
            (stats.minimum[i], lo),
            (stats.maximum[i], hi),
        ):
            assert got.tolist() == want  # bit for bit
    x, y = campaign.training_data()
    two_pass = aggregate(x, y)
    np.testing.assert_array_equal(stats.positions, two_pass.positions)
    np.testing.assert_array_equal(stats.counts, two_pass.counts)
    np.testing.assert_allclose(stats.means, two_pass.means, rtol=1e-13)  # exact Σθ vs Σθ added in floats
    scale = np.maximum(two_pass.sum_squares, np.sum(y**2, axis=0) * 1e-16)
    assert np.all(np.abs(stats.sum_squares.sum(axis=0) - two_pass.sum_squares) <= 1e-12 * scale)
    assert store.gp_data_count() == x.shape[0]
    report = check_campaign(campaign)
    assert report.healthy, report.problems


def _campaign(campaign_config, tmp_path) -> Campaign:
    return Campaign.init(tmp_path / "c", campaign_config())


def _rows(rng: np.random.Generator, positions: list[float], n: int) -> tuple[np.ndarray, np.ndarray]:
    p = rng.choice(positions, size=n)
    theta = np.column_stack([0.157 + 1e-3 * np.sin(8 * p), 1e-5 * (1 + p)]) + rng.normal(0, [1e-4, 1e-7], (n, 2))
    return p[:, None], theta


def _write(path, x, y) -> None:
    np.savez(path, positions=x, estimates=y)


def _appended(campaign_config, tmp_path, rng: np.random.Generator, n: int) -> None:
    """A campaign at tmp_path / 'c' holding one appended file of n estimates at -0.1, 0.0 and 0.1 m."""
    with _campaign(campaign_config, tmp_path) as c:
        _write(tmp_path / "a.npz", *_rows(rng, [-0.1, 0.0, 0.1], n))
        c.append_file(tmp_path / "a.npz")


def _tamper(tmp_path, *statements: tuple[str, tuple]) -> None:
    """Run SQL ``(statement, args)`` pairs on the store at tmp_path / 'c', as damage from outside gpff."""
    db = sqlite3.connect(tmp_path / "c" / STORE_NAME)
    for sql, args in statements:
        db.execute(sql, args)
    db.commit()
    db.close()


def test_statistics_follow_appends_repeats_and_withdrawals_bit_for_bit(campaign_config, tmp_path):
    rng = np.random.default_rng(3)
    sites = [-0.2, -0.0, 0.0, 0.05, 0.1, 0.2, 0.25]  # -0.0 and 0.0 are one position, as numpy.unique has them
    with _campaign(campaign_config, tmp_path) as c:
        for name, n in (("a", 40), ("b", 25)):
            _write(tmp_path / f"{name}.npz", *_rows(rng, sites, n))
            c.append_file(tmp_path / f"{name}.npz")
            _assert_statistics_are_the_rows(c)
        x, y = c.training_data()
        _write(tmp_path / "again.npz", x[:5], y[:5])  # rows already stored: refused, unless told
        with pytest.raises(CampaignError, match="5 of its 5 estimate"):
            c.append_file(tmp_path / "again.npz")
        c.append_file(tmp_path / "again.npz", allow_repeats=True)
        _assert_statistics_are_the_rows(c)
        c.unappend_file(tmp_path / "a.npz", rows=(3, 17))
        _assert_statistics_are_the_rows(c)
        c.unappend_file(tmp_path / "again.npz")
        _assert_statistics_are_the_rows(c)
        withdrawn = tmp_path / "withdrawn-rows.npz"  # rows 3-17 of a.npz are no GP data: appending them is new
        xa, ya = np.load(tmp_path / "a.npz")["positions"], np.load(tmp_path / "a.npz")["estimates"]
        _write(withdrawn, xa[2:17], ya[2:17])
        assert c.append_file(withdrawn) == 15
        _assert_statistics_are_the_rows(c)
        _write(tmp_path / "one-more.npz", xa[:1], ya[:1])  # row 1 of a.npz still is
        with pytest.raises(CampaignError, match="1 of its 1 estimate"):
            c.append_file(tmp_path / "one-more.npz")


def test_withdrawing_the_extremes_and_the_order_of_the_rows(campaign_config, tmp_path):
    """The exact sums do not depend on the order of the rows; a withdrawal of a position's extremes finds
    them again from what remains."""
    rng = np.random.default_rng(12)
    sites = [-0.1, 0.0, 0.1]
    x, y = _rows(rng, sites, 30)
    at = x[:, 0] == 0.0
    lo, hi = np.argmin(np.where(at, y[:, 0], np.inf)), np.argmax(np.where(at, y[:, 1], -np.inf))
    taken = np.zeros(len(x), bool)
    taken[[lo, hi]] = True  # the smallest θ₁ and the largest θ₂ at 0.0 go in a file of their own
    with _campaign(campaign_config, tmp_path) as c:
        _write(tmp_path / "rest.npz", x[~taken], y[~taken])
        _write(tmp_path / "extremes.npz", x[taken], y[taken])
        c.append_file(tmp_path / "extremes.npz")
        c.append_file(tmp_path / "rest.npz")
        _assert_statistics_are_the_rows(c)
        c.unappend_file(tmp_path / "extremes.npz")
        _assert_statistics_are_the_rows(c)
        withdrawn = c.store.position_statistics()
    reversed_rows = tmp_path / "reversed.npz"
    _write(reversed_rows, x[~taken][::-1], y[~taken][::-1])
    with _campaign(campaign_config, tmp_path / "fresh") as c:
        c.append_file(reversed_rows)
        fresh = c.store.position_statistics()
    assert withdrawn is not None and fresh is not None
    for name in ("positions", "counts", "sums", "sum_squares", "minimum", "maximum"):
        np.testing.assert_array_equal(getattr(withdrawn, name), getattr(fresh, name))  # bit for bit


def test_extremes_are_found_again_whatever_text_the_positions_were_written_in(campaign_config, tmp_path):
    """Rows are looked up by the position texts gpff writes; a store written otherwise (here '[1e-1]' for
    0.1) is read by the texts it holds."""
    rng = np.random.default_rng(13)
    x, y = _rows(rng, [0.1, 0.2], 20)
    first = int(np.argmax(np.where(x[:, 0] == 0.1, y[:, 0], -np.inf)))
    with _campaign(campaign_config, tmp_path) as c:
        _write(tmp_path / "max.npz", x[first : first + 1], y[first : first + 1])
        _write(tmp_path / "rest.npz", np.delete(x, first, 0), np.delete(y, first, 0))
        c.append_file(tmp_path / "max.npz")
        c.append_file(tmp_path / "rest.npz")
        db = c.store.connection()
        db.execute("UPDATE estimates SET position = '[1e-1]' WHERE position = '[0.1]'")
        db.commit()
        c.unappend_file(tmp_path / "max.npz")
        _assert_statistics_are_the_rows(c)


def test_likelihood_from_stored_statistics_equals_the_full_data_likelihood(campaign_config, tmp_path):
    rng = np.random.default_rng(11)
    kernel, noise = C(2e-6) * RBF(0.15), 3e-8
    with _campaign(campaign_config, tmp_path) as c:
        _write(tmp_path / "a.npz", *_rows(rng, [-0.2, -0.1, 0.0, 0.07, 0.15, 0.22], 37))
        c.append_file(tmp_path / "a.npz")
        data = repeated_measurements(c.store.position_statistics())
        x, y = c.training_data()
    assert data.n_total == 37 and data.n_unique == 6
    full = kernel(x) + noise * np.eye(x.shape[0])
    test_x = np.linspace(-0.25, 0.25, 9)[:, None]
    for col in range(2):
        ours = log_marginal_likelihood(kernel, data, noise, 0.0, column=col)
        dense = scipy.stats.multivariate_normal(np.zeros(x.shape[0]), full).logpdf(y[:, col])
        sk = GaussianProcessRegressor(kernel + WhiteKernel(noise), alpha=0.0, optimizer=None).fit(x, y[:, col])
        assert abs(ours - dense) <= 1e-10 * abs(dense), (ours, dense)
        assert abs(ours - sk.log_marginal_likelihood_value_) <= 1e-10 * abs(dense)
        # the mean of the data is profiled out alike: the dense likelihood at μ̂ = 1ᵀΣ⁻¹y / 1ᵀΣ⁻¹1
        one = np.ones(x.shape[0])
        mu = float(one @ np.linalg.solve(full, y[:, col]) / (one @ np.linalg.solve(full, one)))
        dense_mu = scipy.stats.multivariate_normal(np.full(x.shape[0], mu), full).logpdf(y[:, col])
        assert abs(log_marginal_likelihood(kernel, data, noise, None, column=col) - dense_mu) <= 1e-10 * abs(dense_mu)
    # predictions: the model fitted from the statistics, the literal posterior on every row, the model on the rows
    fixed = {"noise_variance": noise, "noise_variance_bounds": "fixed", "optimizer": None}
    model = ParameterModel([kernel, kernel], **fixed).fit_statistics(data)
    on_rows = ParameterModel([kernel, kernel], **fixed).fit(x, y)
    mean, std = model.predict(test_x, return_std=True)
    ks = kernel(test_x, x)
    literal_mean = ks @ np.linalg.solve(full, y)
    literal_var = kernel.diag(test_x) - np.einsum("ij,ji->i", ks, np.linalg.solve(full, ks.T))
    np.testing.assert_allclose(mean, literal_mean, rtol=1e-10, atol=1e-10 * np.abs(literal_mean).max())
    np.testing.assert_allclose(std**2, np.column_stack([literal_var] * 2), rtol=1e-8)
    mean_rows, std_rows = on_rows.predict(test_x, return_std=True)
    np.testing.assert_allclose(mean, mean_rows, rtol=1e-12)
    np.testing.assert_allclose(std, std_rows, rtol=1e-12)
    np.testing.assert_allclose(model.log_marginal_likelihood_, on_rows.log_marginal_likelihood_, rtol=1e-12)


def test_campaign_gps_fitted_from_statistics_agree_with_the_fit_on_the_rows(campaign_config, tmp_path, monkeypatch):
    rng = np.random.default_rng(5)
    with _campaign(campaign_config, tmp_path) as c:
        _write(tmp_path / "a.npz", *_rows(rng, list(np.linspace(-0.25, 0.25, 9)), 60))
        c.append_file(tmp_path / "a.npz")
        assert c.gp_statistics() is None  # 60 estimates: fitted on the rows, as before
        on_rows = c.parameter_model()
        status_rows = c.status()
    monkeypatch.setattr(engine, "FIT_FROM_ROWS_LIMIT", 10)
    with Campaign.open(tmp_path / "c") as c:
        assert c.gp_statistics() is not None
        from_stats = c.parameter_model()
        status_stats = c.status()  # kept one answered: same store state
        assert status_stats == status_rows
        computed = compute_status(c)
        np.testing.assert_array_equal(c.training_positions(), np.unique(c.training_data()[0], axis=0))
    np.testing.assert_allclose(from_stats.log_marginal_likelihood_, on_rows.log_marginal_likelihood_, rtol=1e-9)
    q = np.linspace(-0.25, 0.25, 21)[:, None]
    m1, s1 = from_stats.predict(q, return_std=True)
    m0, s0 = on_rows.predict(q, return_std=True)
    for col in range(m0.shape[1]):
        np.testing.assert_allclose(m1[:, col], m0[:, col], rtol=1e-6, atol=1e-6 * np.abs(m0[:, col]).max())
    np.testing.assert_allclose(s1, s0, rtol=1e-5)
    assert computed["next_position"] == status_rows["next_position"]
    for a, b in zip(computed["extrapolation"]["parameters"], status_rows["extrapolation"]["parameters"]):
        assert math.isclose(a["spread"], b["spread"], rel_tol=1e-12) and a["flagged"] == b["flagged"]


def _to_schema_3(directory) -> None:
    """Make ``directory``'s store look as gpff wrote it with schema 3 (no row keys, no position statistics)."""
    db = sqlite3.connect(directory / STORE_NAME)
    db.execute("DROP INDEX estimates_row_key")
    db.execute("DROP TABLE position_statistics")
    db.execute("ALTER TABLE estimates DROP COLUMN row_key")
    db.execute("UPDATE meta SET value = '3' WHERE key = 'schema_version'")
    db.commit()
    db.close()


def test_a_schema_3_store_is_read_as_is_and_upgraded_by_its_first_append(campaign_config, tmp_path):
    rng = np.random.default_rng(8)
    with _campaign(campaign_config, tmp_path) as c:
        _write(tmp_path / "a.npz", *_rows(rng, [-0.1, 0.0, 0.1, 0.2], 20))
        c.append_file(tmp_path / "a.npz")
        c.unappend_file(tmp_path / "a.npz", rows=(1, 4))
        before = c.training_data()
    _to_schema_3(tmp_path / "c")
    with Campaign.open(tmp_path / "c", readonly=True) as c:
        assert c.store.position_statistics() is None and c.status()["parameter_names"]
        report = check_campaign(c)
        assert report.healthy, report.problems
        x, y = c.training_data()
        np.testing.assert_array_equal(x, before[0])
        np.testing.assert_array_equal(y, before[1])
    with Campaign.open(tmp_path / "c") as c:
        _write(tmp_path / "again.npz", x[:2], y[:2])  # the row check of an old store reads its rows
        with pytest.raises(CampaignError, match="2 of its 2 estimate"):
            c.append_file(tmp_path / "again.npz")
        assert c.store._stored_version() == 3
        _write(tmp_path / "b.npz", *_rows(rng, [0.0, 0.15], 6))
        c.append_file(tmp_path / "b.npz")
        assert c.store._stored_version() == 5
        _assert_statistics_are_the_rows(c)
        keys = dict(c.store.connection().execute("SELECT id, row_key FROM estimates"))
        for i, p, t in c.store.connection().execute("SELECT id, position, theta FROM estimates"):
            e = c.store._position(p, ""), c.store._array(t, "estimates")
            assert keys[i] == row_key(*e)
        with pytest.raises(CampaignError, match="2 of its 2 estimate"):  # now through the index
            c.append_file(tmp_path / "again.npz")


def test_a_schema_4_store_is_read_as_is_and_made_exact_by_its_next_estimate(campaign_config, tmp_path):
    rng = np.random.default_rng(14)
    _appended(campaign_config, tmp_path, rng, 30)
    _tamper(  # as gpff wrote it with schema 4 (no exact sums), and one position's Σθ off
        tmp_path,
        ("ALTER TABLE position_statistics DROP COLUMN exact", ()),
        ("UPDATE position_statistics SET sums = ? WHERE rowid = 1", (encode_array([0.1, 1e-5]),)),
        ("UPDATE meta SET value = '4' WHERE key = 'schema_version'", ()),
    )
    with Campaign.open(tmp_path / "c", readonly=True) as c:
        assert c.store.position_statistics() is not None
        problems = check_campaign(c).problems  # schema 4's sums are compared to rounding: this one is off
        assert len(problems) == 1 and "sums differ" in problems[0], problems
    with Campaign.open(tmp_path / "c") as c:
        _write(tmp_path / "b.npz", *_rows(rng, [0.0, 0.2], 6))
        c.append_file(tmp_path / "b.npz")
        assert c.store._stored_version() == 5
        _assert_statistics_are_the_rows(c)  # computed again from the rows, exactly


@pytest.mark.parametrize(
    "exact, problem",
    [
        (
            '{"s": ["1", "1"], "q": ["1", "1"], "lo": [[[0.1, 1]], [[1e-5, 1]]], "hi": [[[0.2, 2]], [[2e-5, 2]]]}',
            "not those",
        ),
        ("[" * 2700 + "]" * 2700, "not valid JSON"),
        ('{"s": ["1"], "q": ["1"], "lo": [[[0.1, 1]]], "hi": [[[0.2, 2]]]}', "not 2"),
    ],
    ids=["sums", "nesting", "parameters"],
)
def test_damaged_exact_sums_are_named_by_every_command(campaign_config, tmp_path, gpff, user_error, exact, problem):
    """A damaged exact-sums column is refused by name, never a traceback, and never read as other GP data."""
    rng = np.random.default_rng(15)
    _appended(campaign_config, tmp_path, rng, 30)
    _tamper(
        tmp_path,
        (
            "UPDATE position_statistics SET exact = ? WHERE rowid = (SELECT MIN(rowid) FROM position_statistics)",
            (exact,),
        ),
    )
    _write(tmp_path / "b.npz", *_rows(rng, [0.0, 0.2], 6))
    rc, _, err = gpff("campaign", "append", "--no-refit", tmp_path / "c", tmp_path / "b.npz")
    user_error(rc, err, "damaged", "table position_statistics", problem)
    rc, out, err = gpff("campaign", "check", tmp_path / "c")  # each position's statistics against the rows
    user_error(rc, err, "damaged")
    assert "table position_statistics, position" in out and "Traceback" not in err


def test_statistics_floats_that_are_not_those_of_the_exact_sums_are_refused(campaign_config, tmp_path):
    _appended(campaign_config, tmp_path, np.random.default_rng(16), 30)
    _tamper(
        tmp_path, ("UPDATE position_statistics SET sum_squares = ? WHERE rowid = 1", (encode_array([1e-4, 1e-10]),))
    )
    with Campaign.open(tmp_path / "c", readonly=True) as c:
        with pytest.raises(StoreError, match="not those of its exact sums"):
            c.store.position_statistics()


def test_check_reports_damaged_statistics_and_row_keys(campaign_config, tmp_path):
    _appended(campaign_config, tmp_path, np.random.default_rng(9), 12)
    _tamper(
        tmp_path,
        (
            "UPDATE position_statistics SET count = count + 1 WHERE rowid = (SELECT MIN(rowid) FROM position_statistics)",
            (),
        ),
        ("UPDATE estimates SET row_key = row_key + 1 WHERE id = 5", ()),
        ("DELETE FROM position_statistics WHERE rowid = (SELECT MAX(rowid) FROM position_statistics)", ()),
    )
    with Campaign.open(tmp_path / "c", readonly=True) as c:
        problems = check_campaign(c).problems
    assert any("id 5: row_key" in p for p in problems), problems
    assert any("count" in p and "differ" in p for p in problems), problems
    assert any("missing; the estimates hold" in p for p in problems), problems


def _kept_fit(directory) -> dict:
    with Store.open(directory, readonly=True) as store:
        return store.derived_latest(refit.KEPT_NAME, refit._tag())


def _full_search(c: Campaign):
    cfg = c.config
    model = factory.build_parameter_model(cfg.gp, cfg.domain, cfg.seed, optimize=True)
    return model.fit_statistics(repeated_measurements(c.gp_statistics()))


def test_a_refit_of_the_same_statistics_takes_the_kept_fit_bit_for_bit_and_new_data_search_again(
    campaign_config, tmp_path, monkeypatch
):
    monkeypatch.setattr(engine, "FIT_FROM_ROWS_LIMIT", 10)
    rng = np.random.default_rng(12)
    sites = list(np.linspace(-0.25, 0.25, 9))
    directory = tmp_path / "c"
    for name, n in (("a", 200), ("b", 10)):
        _write(tmp_path / f"{name}.npz", *_rows(rng, sites, n))
    searches = [0]
    search = ParameterModel.fit_statistics

    def counted(self, data, *, warm_start=None, refine=True):
        searches[0] += warm_start is None or refine
        return search(self, data, warm_start=warm_start, refine=refine)

    monkeypatch.setattr(ParameterModel, "fit_statistics", counted)
    with _campaign(campaign_config, tmp_path) as c:
        c.append_file(tmp_path / "a.npz")
        first = c.parameter_model()
        record = c._kept_fit
        assert record is not None and searches[0] == 1
    assert _kept_fit(directory) == record  # kept in the store, for the next process
    with Campaign.open(directory) as c:  # the same statistics in a new process: the kept fit, no search
        again = c.parameter_model()
        assert searches[0] == 1
        assert c.parameter_model() is again  # nothing changed: no refit at all
    assert [k.theta.tolist() for k in again.kernels_] == [k.theta.tolist() for k in first.kernels_]
    assert again.noise_variance_.tolist() == first.noise_variance_.tolist()
    assert again.log_marginal_likelihood_.tolist() == first.log_marginal_likelihood_.tolist()
    q = np.linspace(-0.25, 0.25, 11)[:, None]
    for a, b in zip(again.predict(q, return_std=True), first.predict(q, return_std=True)):
        np.testing.assert_array_equal(a, b)
    with Campaign.open(directory) as c:  # new estimates: a full search, equal to one made from scratch
        c.append_file(tmp_path / "b.npz")
        model = c.parameter_model()
        assert searches[0] == 2 and c._kept_fit["data"] != record["data"]
        scratch = _full_search(c)
    np.testing.assert_array_equal(model.log_marginal_likelihood_, scratch.log_marginal_likelihood_)
    with Campaign.open(directory) as c:  # a withdrawal: the statistics changed, a search
        c.unappend_file(tmp_path / "b.npz")
        back = c.parameter_model()
        assert searches[0] == 4  # (the third: the search from scratch above)
    np.testing.assert_array_equal(back.log_marginal_likelihood_, first.log_marginal_likelihood_)


def test_a_kept_fit_of_other_inputs_or_data_is_not_used(campaign_config, tmp_path, monkeypatch):
    monkeypatch.setattr(engine, "FIT_FROM_ROWS_LIMIT", 10)
    rng = np.random.default_rng(13)
    with _campaign(campaign_config, tmp_path) as c:
        _write(tmp_path / "a.npz", *_rows(rng, list(np.linspace(-0.25, 0.25, 7)), 100))
        c.append_file(tmp_path / "a.npz")
        c.parameter_model()
        record = dict(c._kept_fit)
        stats = c.gp_statistics()
        inputs = refit.fit_inputs_digest(c)
    assert refit.kept_optima(record, inputs, stats) is not None
    assert refit.kept_optima(record, "0" * 64, stats) is None  # other configuration or gpff version
    nudged = stats.sums.copy()
    nudged[0, 0] = np.nextafter(nudged[0, 0], np.inf)  # one bit of one Σθ
    other = type(stats)(**{**stats.__dict__, "sums": nudged})
    assert refit.kept_optima(record, inputs, other) is None  # other data
    assert refit.kept_optima({**record, "format": 0}, inputs, stats) is None
    assert refit.kept_optima({**record, "optima": "junk"}, inputs, stats) is None  # a damaged cache
    assert refit.kept_optima({**record, "optima": [[[1.0, "x"]]] * 2}, inputs, stats) is None
    assert refit.kept_optima(None, inputs, stats) is None


def test_append_and_unappend_keep_the_status_so_that_status_is_answered_from_the_store(campaign_config, tmp_path, gpff):
    directory = tmp_path / "c"
    assert gpff("campaign", "init", directory, "--config", campaign_config())[0] == 0
    _write(tmp_path / "a.npz", *_rows(np.random.default_rng(14), [-0.2, -0.1, 0.0, 0.1, 0.2], 30))
    tag = f"status-{STATUS_FORMAT}/gpff-{__version__}"
    for command in (("append", directory, tmp_path / "a.npz"), ("unappend", directory, "--file", tmp_path / "a.npz")):
        rc, out, err = gpff("campaign", *command)
        assert rc == 0 and err == "", err
        with Store.open(directory, readonly=True) as store:
            kept = store.derived("status", tag)
        assert kept is not None
        with Campaign.open(directory, readonly=True) as c:
            assert kept["status"] == compute_status(c)


def test_status_and_report_past_the_limit_decode_no_estimate(campaign_config, tmp_path, monkeypatch):
    rng = np.random.default_rng(15)
    with _campaign(campaign_config, tmp_path) as c:
        _write(tmp_path / "a.npz", *_rows(rng, [-0.2, -0.1, 0.0, 0.1, 0.2], 40))
        c.append_file(tmp_path / "a.npz")
        c.unappend_file(tmp_path / "a.npz", rows=(1, 3))
        x, y = c.training_data()
    monkeypatch.setattr(engine, "FIT_FROM_ROWS_LIMIT", 10)

    def refused(self):
        raise AssertionError("an estimate was decoded")

    monkeypatch.setattr(Store, "estimates", refused)
    from gpff.campaign.snapshot import campaign_snapshot

    with Campaign.open(tmp_path / "c", readonly=True) as c:
        status = compute_status(c)
        snap = campaign_snapshot(c)
    assert status["hyperparameters"]["optimized"]
    two_pass = aggregate(x, y)
    assert snap.train_means
    np.testing.assert_array_equal(snap.train_x, two_pass.positions)
    np.testing.assert_allclose(snap.train_y, two_pass.means, rtol=1e-13)  # exact Σθ vs Σθ added in floats
    rows = dict(snap.summary)
    assert any(v == "37 (37 from normal operation)" for v in rows.values()), rows
