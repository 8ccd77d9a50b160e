"""Tests of the campaign store and its array blobs."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gpff.campaign.blobs import CorruptBlobError, decode_array, encode_array
from gpff.campaign.store import (
    SCHEMA_VERSION,
    STORE_NAME,
    DecisionRecord,
    EstimateRecord,
    RequestRecord,
    Store,
    StoreError,
    TrialRecord,
)


@settings(max_examples=50, deadline=None, derandomize=True)
@given(arrays(np.float64, st.tuples(st.integers(0, 5), st.integers(1, 3))))
def test_blob_round_trip_is_bitwise(arr):
    out = decode_array(encode_array(arr))
    assert out.shape == arr.shape
    assert out.tobytes() == np.ascontiguousarray(arr).tobytes()


def test_blob_corruption_is_detected():
    blob = bytearray(encode_array(np.arange(100.0)))
    with pytest.raises(CorruptBlobError):
        decode_array(bytes(blob[:-5]))
    blob[-3] ^= 0xFF
    with pytest.raises(CorruptBlobError):
        decode_array(bytes(blob))
    with pytest.raises(CorruptBlobError, match="magic"):
        decode_array(b"nonsense")


def _trial(step, k):
    rng = np.random.default_rng(step * 100 + k)
    e = rng.normal(size=50)
    return TrialRecord(
        step,
        k,
        np.array([0.1]),
        np.zeros(2),
        np.ones(2),
        rng.normal(size=50),
        e,
        float(np.linalg.norm(e)),
        float(np.abs(e).max()),
        "machine",
    )


def test_store_round_trip(tmp_path):
    with Store.create(tmp_path, {"config": "x = 1"}) as store:
        store.add_decision(DecisionRecord(0, np.array([0.1]), 3, "list", None, None, {"l": 0.1}))
        store.add_trial(_trial(0, 0))
        store.add_trial(_trial(0, 1), file_sha256="abc")
        store.add_estimates([EstimateRecord(0, np.array([0.1]), np.ones(2), "ilc")])
        store.add_request(RequestRecord("r0", 0, 2, "out/r0.npz", "pending"))
    with Store.open(tmp_path) as store:
        assert store.meta()["config"] == "x = 1"
        assert store.meta()["schema_version"] == str(SCHEMA_VERSION)
        trials = store.trials()
        assert [(t.step, t.trial) for t in trials] == [(0, 0), (0, 1)]
        np.testing.assert_array_equal(trials[1].error, _trial(0, 1).error)
        assert store.has_file("abc") and not store.has_file("def")
        assert store.decisions()[0].hyperparameters == {"l": 0.1}
        assert store.requests("pending")[0].request_id == "r0"
        store.mark_request_done("r0")
        assert store.requests("pending") == []
        assert store.trial_count() == 2


def test_duplicate_trial_is_refused_and_store_unchanged(tmp_path):
    with Store.create(tmp_path, {}) as store:
        store.add_decision(DecisionRecord(0, np.array([0.1]), None, "list", None, None, {}))
        store.add_trial(_trial(0, 0))
        before = store.dump()
        with pytest.raises(StoreError, match="another process is running this campaign"):
            store.add_trial(_trial(0, 0))
        assert store.dump() == before


def test_transaction_rolls_back_as_a_whole(tmp_path):
    with Store.create(tmp_path, {}) as store:
        store.add_decision(DecisionRecord(0, np.array([0.1]), None, "list", None, None, {}))
        before = store.dump()
        with pytest.raises(RuntimeError):
            with store.transaction():
                store.add_trial(_trial(0, 0))
                raise RuntimeError("killed half-way")
        assert store.dump() == before


def test_newer_schema_is_refused(tmp_path):
    Store.create(tmp_path, {}).close()
    db = sqlite3.connect(tmp_path / STORE_NAME)
    db.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION + 1),))
    db.commit()
    db.close()
    with pytest.raises(StoreError, match="newer"):
        Store.open(tmp_path)


def test_missing_and_garbage_store(tmp_path):
    with pytest.raises(StoreError, match="no campaign store"):
        Store.open(tmp_path)
    (tmp_path / STORE_NAME).write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(StoreError, match="not a readable"):
        Store.open(tmp_path)


def test_create_refuses_existing(tmp_path):
    Store.create(tmp_path, {}).close()
    with pytest.raises(StoreError, match="already exists"):
        Store.create(tmp_path, {})


@pytest.mark.parametrize(
    "position, theta, problem",
    [
        ([np.nan], [1.0, 2.0], "not finite"),
        ([0.1], [np.inf, 2.0], "not finite"),
        ([0.1], [1e101, 2.0], r"exceeds 1e\+100"),
    ],
)
def test_estimates_the_statistics_cannot_hold_are_refused_and_nothing_is_recorded(tmp_path, position, theta, problem):
    with Store.create(tmp_path, {"config": "x = 1"}) as store:
        good = EstimateRecord(None, np.array([0.0]), np.ones(2), "op")
        with pytest.raises(ValueError, match=problem):
            store.add_estimates([good, EstimateRecord(None, np.array(position), np.array(theta), "op")])
        assert store.gp_data_count() == 0
