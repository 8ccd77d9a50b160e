"""Continuous learning (appended estimates) and the posterior-std stopping rule."""

from __future__ import annotations

import sqlite3
import warnings

import numpy as np
import pytest

from gpff.campaign.engine import Campaign, CampaignError
from gpff.campaign.store import SCHEMA_VERSION, STORE_NAME, Store
from gpff.cli import main
from gpff.signals_io import file_checksum


def _finished(campaign_config, tmp_path, **replace):
    cfg = campaign_config(replace=replace or None)
    c = Campaign.init(tmp_path / "c", cfg)
    c.run(c.machine())
    return c


def test_append_cli_adds_estimates_and_the_gp_uses_them(campaign_config, tmp_path, capsys):
    c = _finished(campaign_config, tmp_path)
    x0, y0 = c.training_data()
    c.close()
    path = tmp_path / "operation.csv"
    path.write_text("# estimates logged during production\np_m,k_fa,k_fs\n0.0123,0.157,1.5e-5\n-0.0777,0.157,9e-6\n")
    assert main(["campaign", "append", str(tmp_path / "c"), str(path)]) == 0
    assert "appended 2 estimate(s)" in capsys.readouterr().out
    with Campaign.open(tmp_path / "c") as c:
        x, y = c.training_data()
        assert x.shape[0] == x0.shape[0] + 2
        np.testing.assert_array_equal(x[-2:, 0], [0.0123, -0.0777])
        np.testing.assert_array_equal(y[-2:], [[0.157, 1.5e-5], [0.157, 9e-6]])
        assert [e.source for e in c.store.estimates()][-1] == "operation:operation.csv"
        # the refit GPs now pass close to the appended snap estimate (1e-15 noise variance: std 3e-8 kg s²)
        mean, std = c.parameter_model().predict(np.array([[0.0123]]), return_std=True)
        assert abs(mean[0, 1] - 1.5e-5) < 3 * std[0, 1] + 1e-7


@pytest.mark.parametrize(
    "content, message",
    [
        ("p,a,b\n0.01,0.157,nan\n", "NaN"),
        ("p,a\n0.01,0.157\n", "columns"),
        ("p,a,b\n0.9,0.157,1e-5\n", "inside the domain"),
        ("p,a,b\n", "no estimates"),
        ("p,a,b\n0.01,abc,1e-5\n", "cannot read"),
    ],
)
def test_append_bad_file_exit_2_store_unchanged(campaign_config, tmp_path, capsys, content, message):
    _finished(campaign_config, tmp_path).close()
    with Store.open(tmp_path / "c") as s:
        before = s.dump()
    path = tmp_path / "bad.csv"
    path.write_text(content)
    assert main(["campaign", "append", str(tmp_path / "c"), str(path)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    with Store.open(tmp_path / "c") as s:
        assert s.dump() == before


def test_append_npz_and_truncated_npz(campaign_config, tmp_path, capsys):
    _finished(campaign_config, tmp_path).close()
    good = tmp_path / "ok.npz"
    np.savez(good, positions=np.array([[0.01]]), estimates=np.array([[0.157, 1e-5]]))
    assert main(["campaign", "append", str(tmp_path / "c"), str(good)]) == 0
    bad = tmp_path / "bad.npz"
    bad.write_bytes(good.read_bytes()[:-20])
    assert main(["campaign", "append", str(tmp_path / "c"), str(bad)]) == 2
    assert "corrupted or truncated" in capsys.readouterr().err


def test_sequential_design_conditions_on_off_grid_estimates(campaign_config, tmp_path):
    cfg = campaign_config(replace={"n_positions = 5": "n_positions = 3"})
    with Campaign.init(tmp_path / "a", cfg) as a, Campaign.init(tmp_path / "b", cfg) as b:
        for c in (a, b):  # learn the first position
            m = c.machine()
            for _ in range(c.config.ilc.trials):
                plan = c.next_trial()
                c.record(plan, m.run_trial(plan.position, plan.reference, plan.feedforward).error)
        b.append_estimates([[0.1234]], [[0.157, 1.0e-5]])
        da, db = a.decide(1), b.decide(1)
        # off-grid data: the design conditions on them; δ(p) is recorded either way and changes near 0.1234 m
        assert da.deltas is not None and db.deltas is not None
        near = np.argmin(np.abs(b.candidates[:, 0] - 0.1234))
        assert db.deltas[near] < da.deltas[near]
        assert 0 <= db.candidate_index < len(b.candidates)


def test_std_tolerance_stops_exactly_when_the_posterior_std_falls_below_it(campaign_config, tmp_path):
    tol = 2.5e-6  # kg s²: about a quarter of the snap GP's prior std
    cfg = campaign_config(
        replace={
            "n_positions = 5": f"n_positions = 20\nstd_tolerance = {tol}",
            "optimize = true": "optimize = false",
        }
    )
    with Campaign.init(tmp_path / "c", cfg) as c:
        c.run(c.machine())
        assert c.finished()
        steps = c.completed_steps()
        assert 1 <= steps < 20
        x, y = c.training_data()
        per_step = c.config.ilc.data_last - c.config.ilc.data_first + 1

        def max_std(n_steps):
            from gpff.campaign import factory

            model = factory.build_parameter_model(c.config.gp, c.config.domain, c.config.seed, optimize=False)
            model.fit(x[: n_steps * per_step], y[: n_steps * per_step])
            return float(np.max(model.predict(c.candidates, return_std=True)[1][:, 1]))

        assert max_std(steps) < tol <= max_std(steps - 1) if steps > 1 else max_std(steps) < tol


def test_append_csv_without_header_keeps_every_row(campaign_config, tmp_path, capsys):
    c = _finished(campaign_config, tmp_path)
    n0 = c.training_data()[0].shape[0]
    c.close()
    path = tmp_path / "noheader.csv"
    path.write_text("0.1,0.157,2e-5\n0.2,0.157,1e-5\n")
    assert main(["campaign", "append", str(tmp_path / "c"), str(path)]) == 0
    with Campaign.open(tmp_path / "c") as c:
        assert c.training_data()[0].shape[0] == n0 + 2
    one_nan = tmp_path / "nan.csv"
    one_nan.write_text("0.1,nan,2e-5\n")
    assert main(["campaign", "append", str(tmp_path / "c"), str(one_nan)]) == 2
    assert "NaN" in capsys.readouterr().err


# ----------------------------------------------------------------------------- appended files: once, real, complete


@pytest.fixture
def fresh(campaign_config, tmp_path):
    """A new simulated campaign (estimates can be appended before any trial)."""
    Campaign.init(tmp_path / "c", campaign_config()).close()
    return tmp_path / "c"


def _append(directory, path, capsys) -> tuple[int, str]:
    capsys.readouterr()
    rc = main(["campaign", "append", str(directory), str(path)])
    return rc, capsys.readouterr().err


def _dump(directory):
    with Store.open(directory) as s:
        return s.dump()


def test_a_file_of_estimates_is_appended_once(fresh, tmp_path, capsys):
    path = tmp_path / "est.csv"
    path.write_text("p,a,b\n0.01,0.157,1e-5\n0.02,0.157,1.1e-5\n")
    assert _append(fresh, path, capsys)[0] == 0
    before = _dump(fresh)
    assert before["appended_files"] == [(file_checksum(path), "operation:est.csv", 2)]
    copy = tmp_path / "est-copy.csv"
    copy.write_bytes(path.read_bytes())
    for again in (path, copy):  # the same bytes under any name
        rc, err = _append(fresh, again, capsys)
        assert rc == 2 and "already appended" in err and "'operation:est.csv'" in err and "nothing was added" in err
        assert _dump(fresh) == before
    path.write_text("p,a,b\n0.03,0.157,1e-5\n")  # new contents: new estimates
    assert _append(fresh, path, capsys)[0] == 0
    assert len(_dump(fresh)["estimates"]) == 3


@pytest.mark.parametrize(
    "estimates, dtype",
    [
        (np.array([[0.157 + 1e-3j, 1e-5]]), "complex128"),
        (np.array([[True, False]]), "bool"),
        (np.array([["0.157", "1e-5"]]), "<U5"),
    ],
    ids=["complex", "bool", "text"],
)
def test_append_refuses_estimates_that_are_not_real_numbers(estimates, dtype, fresh, tmp_path, capsys):
    path = tmp_path / "bad.npz"
    np.savez(path, positions=np.array([[0.01]]), estimates=estimates)
    before = _dump(fresh)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning: the imaginary part is not silently dropped
        rc, err = _append(fresh, path, capsys)
    assert rc == 2 and "'estimates'" in err and dtype in err and "real numbers" in err
    assert _dump(fresh) == before


def test_an_estimates_csv_cut_inside_its_last_line_is_refused(fresh, tmp_path, capsys):
    data = b"p,a,b\n0.01,0.157,1.5e-5\n-0.0777,0.157,-2.8770193882607245e-05\n"
    before = _dump(fresh)
    last_line_start = data.rindex(b"\n", 0, len(data) - 1) + 1
    for cut in range(last_line_start + 1, len(data)):  # every cut that leaves part of the last line
        (tmp_path / "cut.csv").write_bytes(data[:cut])
        rc, err = _append(fresh, tmp_path / "cut.csv", capsys)
        assert rc == 2 and "truncated" in err and "line break" in err, (cut, err)
    assert _dump(fresh) == before


def test_a_schema_1_store_is_read_and_upgraded_by_its_first_append(fresh, tmp_path, capsys):
    db = sqlite3.connect(fresh / STORE_NAME)  # a store as gpff wrote it before schema 2
    db.execute("DROP TABLE appended_files")
    db.execute("DELETE FROM meta WHERE key = 'campaign_id'")
    db.execute("UPDATE meta SET value = '1' WHERE key = 'schema_version'")
    db.commit()
    db.close()
    assert main(["campaign", "status", str(fresh)]) == 0
    path = tmp_path / "est.csv"
    path.write_text("0.01,0.157,1e-5\n")
    assert _append(fresh, path, capsys)[0] == 0
    dump = _dump(fresh)
    assert dict(dump["meta"])["schema_version"] == str(SCHEMA_VERSION) == "5"
    assert dump["appended_files"] == [(file_checksum(path), "operation:est.csv", 1)]
    assert _append(fresh, path, capsys)[0] == 2


def _to_schema_1(directory) -> None:
    """Make ``directory``'s store look as gpff wrote it before schema 2."""
    db = sqlite3.connect(directory / STORE_NAME)
    db.execute("DROP TABLE appended_files")
    db.execute("DELETE FROM meta WHERE key = 'campaign_id'")
    db.execute("UPDATE meta SET value = '1' WHERE key = 'schema_version'")
    db.commit()
    db.close()


def _same_estimates_in_four_files(tmp_path):
    """The same 2 estimates as e1.npz, e3.npz (other key order), c1.csv (LF), c2.csv (CRLF): four checksums."""
    positions, estimates = np.array([[0.01], [0.02]]), np.array([[0.157, 1e-5], [0.157, 1.1e-5]])
    np.savez(tmp_path / "e1.npz", positions=positions, estimates=estimates)
    np.savez(tmp_path / "e3.npz", estimates=estimates, positions=positions)
    lines = ["p,a,b"] + [f"{float(p[0])!r},{float(e[0])!r},{float(e[1])!r}" for p, e in zip(positions, estimates)]
    (tmp_path / "c1.csv").write_bytes(("\n".join(lines) + "\n").encode())
    (tmp_path / "c2.csv").write_bytes(("\r\n".join(lines) + "\r\n").encode())
    paths = [tmp_path / n for n in ("e1.npz", "e3.npz", "c1.csv", "c2.csv")]
    assert len({file_checksum(p) for p in paths}) == 4
    return paths


@pytest.mark.parametrize("schema_1", [False, True], ids=["schema-2", "schema-1"])
def test_the_same_estimates_in_another_file_are_refused(schema_1, fresh, tmp_path, capsys):
    first, *others = _same_estimates_in_four_files(tmp_path)
    if schema_1:  # appended by an old gpff (no checksum recorded): the row check still sees them
        with Campaign.open(fresh) as c:
            c.append_estimates(*np.load(first).values(), source="operation:e1.npz")
        _to_schema_1(fresh)
    else:
        assert _append(fresh, first, capsys)[0] == 0
    before = _dump(fresh)
    for again in others:
        rc, err = _append(fresh, again, capsys)
        assert rc == 2 and len(err.strip().splitlines()) == 1, err
        assert again.name in err and "already stored" in err and "'operation:e1.npz'" in err, err
        assert _dump(fresh) == before
    partly_new = tmp_path / "new.csv"  # a cumulative export: one stored row and one new row: refused, unless told
    partly_new.write_text("0.01,0.157,1e-05\n0.03,0.157,1e-5\n")
    rc, err = _append(fresh, partly_new, capsys)
    assert rc == 2 and "1 of its 2 estimate(s) (rows 1)" in err and "--allow-repeats" in err, err
    assert _dump(fresh) == before
    capsys.readouterr()
    assert main(["campaign", "append", str(fresh), str(partly_new), "--allow-repeats"]) == 0
    assert len(_dump(fresh)["estimates"]) == 4


def test_two_campaign_objects_upgrading_a_schema_1_store(fresh, tmp_path):
    _to_schema_1(fresh)
    first, second = _same_estimates_in_four_files(tmp_path)[:2]
    other = tmp_path / "other.csv"
    other.write_text("0.05,0.157,1e-5\n")
    with Campaign.open(fresh) as a, Campaign.open(fresh) as b:  # both opened the schema-1 store
        assert a.append_file(first) == 2
        before = _dump(fresh)
        with pytest.raises(CampaignError, match="was already appended"):  # B sees A's checksum
            b.append_file(first)
        assert _dump(fresh) == before
        assert b.append_file(other) == 1  # and its append finds the table A created (no OperationalError)
    dump = _dump(fresh)
    assert dict(dump["meta"])["schema_version"] == str(SCHEMA_VERSION)
    assert sorted(r[1] for r in dump["appended_files"]) == ["operation:e1.npz", "operation:other.csv"]
