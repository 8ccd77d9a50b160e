"""``gpff campaign check`` and ``unappend``: a damaged store is named, table and row; an append can be taken back.

Tampering is done with plain SQLite on a finished campaign of the test template; every damaged
store must give a one-line message saying the store is damaged and naming the table (never a
TypeError/AttributeError traceback), and ``check`` must list the damaged row.
"""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

from gpff.campaign.engine import Campaign
from gpff.campaign.store import STORE_NAME, Store
from gpff.signals_io import file_checksum


@pytest.fixture
def finished(tmp_path, campaign_config, gpff):
    directory = tmp_path / "c"
    assert gpff("campaign", "init", directory, "--config", campaign_config())[0] == 0
    assert gpff("campaign", "run", directory)[0] == 0
    return directory


def _tamper(directory, sql, *args):
    db = sqlite3.connect(directory / STORE_NAME)
    db.execute("DROP TABLE IF EXISTS derived")  # the status is computed from the (damaged) record
    db.execute(sql, args)
    db.commit()
    db.close()


def test_a_healthy_store_checks_healthy(finished, gpff):
    rc, out, err = gpff("campaign", "check", finished)
    assert rc == 0 and "healthy" in out and "15 trials" in out, err


@pytest.mark.parametrize(
    ("sql", "args", "table", "row"),
    [
        ("UPDATE trials SET error = ? WHERE step = 1 AND trial = 2", ("text, not a blob",), "trials", "step 1 trial 2"),
        ("UPDATE trials SET theta_after = ? WHERE step = 0 AND trial = 0", (12345,), "trials", "step 0 trial 0"),
        ("UPDATE estimates SET position = ? WHERE id = 3", ('{"x": 1}',), "estimates", "id 3"),
        ("UPDATE estimates SET theta = ? WHERE id = 2", (b"GPFA1\x05\x00\x00\x00[1,2]",), "estimates", "id 2"),
        ("UPDATE decisions SET position = ? WHERE step = 2", ("[1, 2",), "decisions", "step 2"),
        ("UPDATE decisions SET hyperparameters = ? WHERE step = 1", ("[1]",), "decisions", "step 1"),
    ],
)
def test_a_tampered_row_is_named_by_every_command(finished, gpff, user_error, sql, args, table, row):
    _tamper(finished, sql, *args)
    before = (finished / STORE_NAME).read_bytes()
    for command in ("status", "report") if table != "trials" else ("report",):  # status reads no signal
        rc, _, err = gpff("campaign", command, finished)
        user_error(rc, err, "is damaged", f"table {table}")
        assert "TypeError" not in err and "AttributeError" not in err
    rc, out, err = gpff("campaign", "check", finished)
    user_error(rc, err, "is damaged", "problem(s)")
    assert f"damaged: table {table}, {row}" in out, out
    assert (finished / STORE_NAME).read_bytes() == before


def test_a_blob_of_wrong_shape_is_found_by_check(finished, gpff, user_error):
    from gpff.campaign.blobs import encode_array

    _tamper(finished, "UPDATE trials SET feedforward = ? WHERE step = 4 AND trial = 1", encode_array(np.zeros(7)))
    rc, out, err = gpff("campaign", "check", finished)
    user_error(rc, err, "is damaged")
    assert "table trials, step 4 trial 1: feedforward has shape (7,)" in out, out


def test_a_damaged_stored_configuration_names_the_store_not_the_users_file(finished, gpff, user_error):
    _tamper(finished, "UPDATE meta SET value = 'x = [' WHERE key = 'config'")
    rc, _, err = gpff("campaign", "status", finished)
    user_error(rc, err, f"stored configuration in {finished / STORE_NAME} is damaged", "table meta")
    rc, out, err = gpff("campaign", "check", finished)
    user_error(rc, err, "is damaged")
    assert "stored configuration" in out


def test_a_damaged_stored_kernel_is_named_when_the_gps_are_used_and_by_check(finished, tmp_path, gpff, user_error):
    """The stored configuration's kernels are built (scikit-learn imported) only when a command uses the GPs:
    one that records only still works, every one that uses them names the damage, and so does check."""
    db = sqlite3.connect(finished / STORE_NAME)
    text = db.execute("SELECT value FROM meta WHERE key = 'config'").fetchone()[0]
    db.close()
    assert text.count("length_scale = 0.2") >= 1
    _tamper(
        finished,
        "UPDATE meta SET value = ? WHERE key = 'config'",
        text.replace("length_scale = 0.2", "length_scale = -0.2", 1),
    )
    estimates = tmp_path / "e.csv"
    estimates.write_text("0.012,0.157,1.1e-5\n", encoding="utf-8")
    rc, out, _ = gpff("campaign", "append", "--no-refit", finished, estimates)
    assert rc == 0 and "appended 1 estimate(s)" in out
    for command in (["status"], ["report", "--out", str(tmp_path / "r")]):
        rc, _, err = gpff("campaign", command[0], finished, *command[1:])
        user_error(rc, err, f"stored configuration in {finished / STORE_NAME} is damaged", "length_scale")
    rc, out, err = gpff("campaign", "check", finished)
    user_error(rc, err, "is damaged")
    assert "stored configuration" in out and "length_scale" in out


def test_integrity_and_schema_damage_are_reported(finished, gpff, user_error):
    _tamper(finished, "DROP TABLE withdrawals")
    rc, out, err = gpff("campaign", "check", finished)
    user_error(rc, err, "is damaged")
    assert "table withdrawals is missing" in out


# -- unappend -------------------------------------------------------------------------------------------


def test_unappend_takes_back_a_mistaken_append_and_records_it(finished, tmp_path, gpff, user_error, store_dump):
    good, bad = tmp_path / "good.csv", tmp_path / "bad.csv"
    good.write_text("0.012,0.157,1.1e-5\n")
    bad.write_text("0.014,150.0,1e-2\n0.016,0.2,2e-5\n")  # a mistaken import (wrong unit)
    with Campaign.open(finished) as c:
        status_before = c.status()
        x0, _ = c.training_data()
    assert gpff("campaign", "append", finished, good)[0] == 0
    assert gpff("campaign", "append", finished, bad)[0] == 0
    with Campaign.open(finished) as c:
        assert len(c.training_data()[0]) == len(x0) + 3
        with_bad = c.status()
    rc, out, err = gpff("campaign", "unappend", finished, "--file", file_checksum(bad)[:10], "--reason", "wrong unit")
    assert rc == 0 and "took back 2 estimate(s)" in out, err
    dump = store_dump(finished)
    assert len(dump["estimates"]) == len(x0) + 3  # nothing deleted: an auditable history
    (w,) = dump["withdrawals"]
    assert w[2] == f"file {file_checksum(bad)}" and w[4] == 2 and w[5] == "wrong unit"
    assert len(dump["withdrawn_estimates"]) == 2
    with Campaign.open(finished) as c:
        x, y = c.training_data()
        assert len(x) == len(x0) + 1 and not np.any(y == 150.0)
        now = c.status()  # the kept status was computed again (the state changed)
        assert now != with_bad
    with Store.open(finished) as store:
        assert store.state().endswith("-w2")
    # the same file again is refused, and so is a second unappend, and an unknown file
    rc, _, err = gpff("campaign", "append", finished, bad)
    user_error(rc, err, "taken back")
    rc, _, err = gpff("campaign", "unappend", finished, "--file", bad)
    user_error(rc, err, "already taken back")
    rc, _, err = gpff("campaign", "unappend", finished, "--file", "0123456789abcdef")
    user_error(rc, err, "no file", "appended files")
    assert gpff("campaign", "unappend", finished, "--file", good)[0] == 0
    with Campaign.open(finished) as c:
        np.testing.assert_array_equal(c.training_data()[0], x0)
        assert c.status()["hyperparameters"] == status_before["hyperparameters"]
    rc, out, err = gpff("campaign", "check", finished)
    assert rc == 0 and "healthy" in out, err


def test_unappend_refusals_change_nothing(finished, gpff, user_error, store_dump, tmp_path):
    before = store_dump(finished)
    rc, _, err = gpff("campaign", "unappend", finished, "--file", tmp_path / "missing.csv")
    user_error(rc, err, "neither the SHA-256")
    assert store_dump(finished) == before


def test_unappend_rows_takes_back_part_of_a_file(finished, tmp_path, gpff, user_error, store_dump):
    mixed = tmp_path / "mixed.csv"
    mixed.write_text("0.010,0.157,1.1e-5\n0.012,150.0,1e-2\n0.014,151.0,1e-2\n0.016,0.158,1.2e-5\n")
    with Campaign.open(finished) as c:
        x0, _ = c.training_data()
    assert gpff("campaign", "append", finished, mixed)[0] == 0
    before = store_dump(finished)
    for rows, why in [("3-5", "outside"), ("0-2", "1 <= FIRST"), ("2-x", "FIRST-LAST"), ("3-2", "FIRST <= LAST")]:
        rc, _, err = gpff("campaign", "unappend", finished, "--file", mixed, "--rows", rows)
        user_error(rc, err, why)
        assert store_dump(finished) == before
    rc, out, err = gpff("campaign", "unappend", finished, "--file", mixed, "--rows", "2-3", "--reason", "unit")
    assert rc == 0 and "took back 2 estimate(s) (rows 2-3)" in out, err
    with Campaign.open(finished) as c:
        x, y = c.training_data()
    np.testing.assert_array_equal(x[: len(x0)], x0)
    np.testing.assert_array_equal(x[len(x0) :, 0], [0.010, 0.016])  # rows 1 and 4 stay GP data
    assert not np.any(y >= 150.0)
    (w,) = store_dump(finished)["withdrawals"]
    assert w[2] == f"file {file_checksum(mixed)} rows 2-3" and w[4] == 2 and w[5] == "unit"
    # a row is taken back once; the rest of the file can follow, and then nothing is left
    rc, _, err = gpff("campaign", "unappend", finished, "--file", mixed, "--rows", "3-4")
    user_error(rc, err, "rows already taken back (3)")
    rc, _, err = gpff("campaign", "unappend", finished, "--file", mixed, "--rows", "3")
    user_error(rc, err, "were already taken back")
    assert gpff("campaign", "unappend", finished, "--file", mixed, "--rows", "4")[0] == 0
    assert gpff("campaign", "unappend", finished, "--file", mixed, "--rows", "1")[0] == 0
    with Campaign.open(finished) as c:
        np.testing.assert_array_equal(c.training_data()[0], x0)
    rc, _, err = gpff("campaign", "unappend", finished, "--file", mixed)
    user_error(rc, err, "already taken back")
    rc, out, err = gpff("campaign", "check", finished)
    assert rc == 0 and "healthy" in out, err
