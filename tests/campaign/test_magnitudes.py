"""Magnitudes at the boundary: whatever the store accepts, every later command can process.

An estimate the GP cannot square (1e155), one six decades beyond its parameter's data, a nonzero one
whose square underflows, and a ``--max-error`` far beyond the move are refused with exit status 2, one
line naming the row and the limit, and the store unchanged. The property test appends random extreme
estimates to a fresh and to a finished campaign: each is refused (store unchanged) or accepted, and then
``status`` and ``report`` succeed. The campaign of the template learns k_fa [kg] and k_fs [kg s²] over a
1-d position in [-0.25, 0.25] m.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gpff.campaign.appended import MAX_RATIO_TO_DATA, MIN_ABS_ESTIMATE
from gpff.campaign.exchange import MAX_ERROR_PER_DISTANCE
from gpff.campaign.store import Store
from gpff.gp import MAX_ABS_ESTIMATE, ParameterModel
from gpff.signals_io import Measurement, read_request, write_measurement


@pytest.fixture
def fresh(tmp_path, campaign_config, gpff):
    directory = tmp_path / "c"
    assert gpff("campaign", "init", directory, "--config", campaign_config())[0] == 0
    return directory


def _csv(path: Path, rows: list[tuple[float, ...]]) -> Path:
    path.write_text("".join(",".join(repr(float(v)) for v in row) + "\n" for row in rows), encoding="utf-8")
    return path


def test_limits_are_what_the_docstrings_state():
    # an independent oracle of the reasons: the square of the limit times 1e2 (bounds) and 1e5 data is finite,
    # the square of 1e155 is not; the smallest estimate's square times the 1e-6 noise factor is a normal float
    assert np.isfinite(np.float64(MAX_ABS_ESTIMATE) ** 2 * 1e2 * 1e5)
    with np.errstate(over="ignore"):
        assert np.isinf(np.float64(1e155) ** 2)
    assert np.float64(MIN_ABS_ESTIMATE) ** 2 * 1e-6 >= np.finfo(float).tiny
    assert MAX_RATIO_TO_DATA == 1e6 and MAX_ERROR_PER_DISTANCE == 1e3


@pytest.mark.parametrize(
    "rows, words",
    [
        ([(0.01, 1e155, 1e-5)], ["row 1", "acceleration [kg]", "1e+155", "1e+100", "Gaussian process"]),
        ([(0.01, 0.1, 1e-5), (0.02, -2e101, 1e-5)], ["row 2", "-2e+101", "1e+100"]),
        ([(0.01, 0.1, 1e-130)], ["row 1", "snap [kg s²]", "1e-130", "below 1e-100"]),
    ],
    ids=["1e155", "second-row", "underflow"],
)
def test_append_refuses_magnitudes_the_gp_cannot_hold(rows, words, fresh, tmp_path, gpff, store_dump, user_error):
    before = store_dump(fresh)
    rc, _, err = gpff("campaign", "append", fresh, _csv(tmp_path / "e.csv", rows))
    user_error(rc, err, *words)
    assert store_dump(fresh) == before


def test_append_refuses_an_estimate_six_decades_beyond_the_parameters_data(
    fresh, tmp_path, gpff, store_dump, user_error
):
    assert gpff("campaign", "append", fresh, _csv(tmp_path / "a.csv", [(0.0, 0.15, 2e-5)]))[0] == 0
    before = store_dump(fresh)
    rc, _, err = gpff("campaign", "append", fresh, _csv(tmp_path / "b.csv", [(0.1, 0.15, 1e-5), (0.2, 0.2e6, 1e-5)]))
    user_error(rc, err, "row 2", "acceleration [kg]", "= 2e+05 exceeds 1.5e+05", "1e+06 x the largest", "0.15")
    assert store_dump(fresh) == before
    rc, _, err = gpff("campaign", "append", fresh, _csv(tmp_path / "c.csv", [(0.1, 0.15e6, 1e-5)]))  # exactly 1e6 x
    assert rc == 0, err


def test_the_first_estimates_are_judged_by_the_absolute_limit_only(fresh, tmp_path, gpff):
    rc, _, err = gpff("campaign", "append", fresh, _csv(tmp_path / "a.csv", [(0.0, 1e100, 1e-100), (0.1, 0.15, 0.0)]))
    assert rc == 0, err
    for command in (["status"], ["report"]):
        rc, _, err = gpff("campaign", *command, fresh)
        assert rc == 0, err


def test_the_fit_refuses_an_estimate_it_cannot_square_with_a_message():
    model = ParameterModel(random_state=0)
    with pytest.raises(ValueError, match=r"row 2, parameter 1 is 1e\+155.*Gaussian process can hold"):
        model.fit(np.array([[0.0], [0.1], [0.2]]), np.array([[1.0], [1e155], [2.0]]))


def test_the_fit_refuses_underflowing_bounds_with_a_message():
    # |y| = 1e-160: the data scale mean(y²) is subnormal, the noise bounds 1e-6 x it underflow to 0 (log: -inf)
    model = ParameterModel(random_state=0)
    with pytest.raises(ValueError, match="bounds are not finite"):
        model.fit(np.array([[0.0], [0.1], [0.2]]), np.array([[1e-160], [-1e-160], [2e-160]]))


# ----------------------------------------------------------------------------- ingest: --max-error


@pytest.fixture
def real(tmp_path, campaign_config, gpff):
    directory = tmp_path / "real"
    assert gpff("campaign", "init", directory, "--config", campaign_config("fx.toml", ".npz"))[0] == 0
    assert gpff("campaign", "next", directory)[0] == 0
    return directory


def _answer(directory: Path, error: float, request_id: str | None = None) -> Path:
    (request,) = (directory / "outbox").glob("*.request.npz")
    req = read_request(request)
    rid = request_id or req.request_id
    path = directory / "inbox" / f"{rid}.measured.npz"
    write_measurement(path, Measurement(rid, np.full(req.n_samples, error), req.ts))
    return path


def test_max_error_has_an_upper_bound(real, gpff, store_dump, user_error):
    answer = _answer(real, 1e300)
    before = store_dump(real)
    rc, _, err = gpff("campaign", "ingest", real, answer, "--max-error", "1e301")
    user_error(rc, err, "--max-error = 1e+301 m", "1000 x reference.distance = 0.5 m", "machine.error_unit")
    assert store_dump(real) == before
    rc, _, err = gpff("campaign", "ingest", real, answer, "--max-error", "0.5")  # allowed, but the file exceeds it
    user_error(rc, err, "peak |error| = 1e+300 m", "--max-error = 0.5 m")
    assert store_dump(real) == before


def test_max_error_of_dashes_is_a_one_line_error(real, gpff, store_dump, user_error):
    answer = _answer(real, 1e-6)
    before = store_dump(real)
    rc, _, err = gpff("campaign", "ingest", real, answer, "--max-error=--")
    user_error(rc, err, "--max-error=--", "no value", "--max-error=VALUE")
    assert store_dump(real) == before


def test_another_campaigns_measurement_names_its_campaign(real, gpff, store_dump, user_error):
    answer = _answer(real, 1e-6, request_id="0123abcd-s000-t00")
    before = store_dump(real)
    rc, _, err = gpff("campaign", "ingest", real, answer)
    user_error(rc, err, "belongs to campaign '0123abcd'", "not this one")
    assert "never requested" not in err and store_dump(real) == before


# ----------------------------------------------------------------------------- the invariant


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished simulated campaign of the template (5 positions, 3 trials each)."""
    from gpff.cli import main

    root = tmp_path_factory.mktemp("finished")
    template = (Path(__file__).parent / "data" / "small-campaign.toml").read_text(encoding="utf-8")
    (root / "c.toml").write_text(template + '\n[machine]\nkind = "beam"\nnoise_std = 1e-9\n', encoding="utf-8")
    assert main(["campaign", "init", str(root / "c"), "--config", str(root / "c.toml")]) == 0
    assert main(["campaign", "run", str(root / "c")]) == 0
    return root / "c"


_MAGNITUDE = st.one_of(
    st.just(0.0),
    st.builds(
        lambda s, e, m: s * m * 10.0**e,
        st.sampled_from([-1.0, 1.0]),
        st.one_of(st.integers(-100, 5), st.integers(-110, 110)),  # mostly accepted, some beyond the limits
        st.floats(1, 9.99),
    ),
)
_ROW = st.tuples(st.floats(-0.25, 0.25), _MAGNITUDE, _MAGNITUDE)


@settings(
    max_examples=6,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(rows=st.lists(_ROW, min_size=1, max_size=4), base=st.sampled_from(["fresh", "finished"]))
def test_whatever_append_accepts_status_and_report_process(rows, base, finished, campaign_config, gpff, store_dump):
    work = Path(tempfile.mkdtemp(prefix="gpff-mag-"))
    try:
        directory = work / "c"
        if base == "finished":
            shutil.copytree(finished, directory)
        else:
            assert gpff("campaign", "init", directory, "--config", campaign_config())[0] == 0
        before = store_dump(directory)
        rc, _, err = gpff("campaign", "append", directory, _csv(work / "e.csv", rows))
        assert rc in (0, 2) and "Traceback" not in err, err
        if rc == 2:
            assert err.startswith("gpff: error: ") and store_dump(directory) == before
            return
        with Store.open(directory) as store:
            assert len(store.estimates()) == len(before["estimates"]) + len(rows)
        for command in ("status", "report"):
            rc, _, err = gpff("campaign", command, directory)
            assert rc == 0, f"{command} after appending {rows}: {err}"
    finally:
        shutil.rmtree(work, ignore_errors=True)


@pytest.mark.parametrize("error", [1e-250, -3e-200])
def test_ingest_refuses_a_trial_whose_update_the_gp_cannot_hold(real, error, gpff, store_dump, user_error):
    answer = _answer(real, error)  # a nonzero error so small that θ = L e is below MIN_ABS_ESTIMATE
    before = store_dump(real)
    rc, _, err = gpff("campaign", "ingest", real, answer)
    user_error(rc, err, "trial 1 at position", "outside what the Gaussian process can hold", "nothing was recorded")
    assert store_dump(real) == before
    answer.unlink()
    assert gpff("campaign", "ingest", real, _answer(real, 1e-6))[0] == 0  # the same request, answered sensibly
