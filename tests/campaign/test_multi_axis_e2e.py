"""End to end: a 2-axis campaign over a 2-D domain with a sequential MI design.

On the toy two-axis machine (multi_axis_toy.py) with ``gpff campaign init/run/status/report``
(in-process; ``run`` and ``status`` once through the command line in subprocesses), and through the file
exchange — ``next``, a target playing the toy that writes the (N, 2) measured error as .npz,
.mat and .csv, ``ingest`` — giving a store equal, row for row, to ``run``'s.
"""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import multi_axis_toy as toy
import numpy as np
import pytest

from gpff.campaign.engine import Campaign
from gpff.campaign.store import STORE_NAME, Store
from gpff.signals_io import Measurement, read_request, write_measurement

HELPER = Path(toy.__file__).resolve()
#: Columns of the trials table that say where a trial came from (differ by design).
TRIAL_SOURCE_COLUMNS = (9, 10)  # source, file_sha256
N_TRIALS = 3 * 2  # stop.n_positions x ilc.trials of the toy template


def _dump(directory: Path) -> dict:
    db = sqlite3.connect(directory / STORE_NAME)
    try:
        return Store(db, directory / STORE_NAME).dump()
    finally:
        db.close()


def _trial_rows(rows):
    return [tuple(v for i, v in enumerate(r) if i not in TRIAL_SOURCE_COLUMNS) for r in rows]


@pytest.fixture(scope="module")
def toy_kind():
    toy.register()
    try:
        yield
    finally:
        toy.unregister()


@pytest.fixture(scope="module")
def simulated(toy_kind, tmp_path_factory):
    """The template on the simulated toy, ``gpff campaign init`` and ``run`` in-process: (directory, store rows)."""
    from gpff.cli import main

    root = tmp_path_factory.mktemp("multi-axis-run")
    config = root / "toy.toml"
    config.write_text(toy.config_text(), encoding="utf-8")
    assert main(["campaign", "init", str(root / "run"), "--config", str(config)]) == 0
    assert main(["campaign", "run", str(root / "run")]) == 0
    return root / "run", _dump(root / "run")


def test_init_run_status_report_in_process(toy_kind, gpff, simulated):
    directory = simulated[0]
    rc, out, err = gpff("campaign", "status", directory, "--json")
    status = json.loads(out)
    assert rc == 0 and status["finished"] and status["trials"] == N_TRIALS, err
    assert len(status["positions_done"]) == 3 and all(len(p) == 2 for p in status["positions_done"])
    assert status["parameter_names"] == ["x: acceleration [kg]", "y: acceleration [kg]", "y: velocity [kg/s]"]
    # two MI picks after the centre, on the 5 x 5 grid, no position twice
    assert status["positions_done"][0] == [0.0, 0.0] and len({tuple(p) for p in status["positions_done"]}) == 3
    with Campaign.open(directory, readonly=True) as campaign:
        x, y = campaign.training_data()
        trials = campaign.store.trials()
    assert x.shape == (3, 2) and y.shape == (3, 3)
    for p, theta in zip(x, y):  # θ learns the toy's masses and friction at each position
        assert theta[:2] == pytest.approx(toy.true_masses(p), rel=0.02)
        # the friction less closely: two trials, and the model SĜ (masses only) differs most from the toy there
        assert theta[2] == pytest.approx(toy.FRICTION_Y, rel=0.15)
    assert trials[-1].error_2norm < 0.05 * trials[0].error_2norm  # ILC on both axes converged
    rc, out, err = gpff("campaign", "report", directory)
    assert rc == 0, err
    html = (directory / "report" / "report.html").read_text(encoding="utf-8")
    assert "Posterior mean (left) and standard deviation (right)" in html  # the 2-D heat maps
    assert (directory / "report" / "figures" / "gp-posterior.png").is_file()
    assert "x 0.5 mm, y 0.3 mm" in html  # the reference row names both axes


def test_the_command_line_in_a_subprocess(tmp_path, simulated):
    """``gpff campaign run`` and ``status`` as their own processes (the toy kind registered by the helper)."""
    config = tmp_path / "toy.toml"
    config.write_text(toy.config_text(), encoding="utf-8")
    directory = tmp_path / "cli"
    with Campaign.init(directory, config):
        pass
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HELPER.parent), os.environ.get("PYTHONPATH", "")])}

    def gpff(*args: object) -> subprocess.CompletedProcess[str]:
        cmd = [sys.executable, str(HELPER), *map(str, args)]
        return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300, check=False)

    run = gpff("campaign", "run", directory)
    assert run.returncode == 0, run.stderr
    status = gpff("campaign", "status", directory, "--json")
    assert status.returncode == 0, status.stderr
    assert json.loads(status.stdout)["trials"] == N_TRIALS
    rows = _dump(directory)
    assert rows["trials"] == simulated[1]["trials"] and rows["estimates"] == simulated[1]["estimates"]


@pytest.mark.parametrize("suffix", [".npz", ".mat", ".csv"])
def test_file_exchange_gives_the_store_of_run(suffix, tmp_path, gpff, simulated):
    config = tmp_path / "fx.toml"
    config.write_text(toy.config_text(suffix), encoding="utf-8")
    directory = tmp_path / "fx"
    assert gpff("campaign", "init", directory, "--config", config)[0] == 0
    k = 0
    while True:
        rc, out, err = gpff("campaign", "next", directory)
        assert rc == 0, err
        if out.startswith("campaign finished"):
            break
        request = read_request(Path(out.strip()))
        assert request.reference.shape == request.feedforward.shape and request.reference.shape[1] == 2
        assert request.axes == ("x", "y") and request.position.shape == (2,)
        error = toy.answer(request, k)
        measured = directory / "inbox" / f"{request.request_id}.measured{suffix}"
        write_measurement(measured, Measurement(request.request_id, error, request.ts), unit="m", axes=request.axes)
        rc, _, err = gpff("campaign", "ingest", directory, measured)
        assert rc == 0, err
        k += 1
    assert k == N_TRIALS
    real, run = _dump(directory), simulated[1]
    assert real["decisions"] == run["decisions"]
    assert _trial_rows(real["trials"]) == _trial_rows(run["trials"])
    assert real["estimates"] == run["estimates"]
    assert {row[9] for row in real["trials"]} == {"file"}


def test_a_measurement_of_one_axis_too_few_is_refused(tmp_path, gpff):
    config = tmp_path / "fx.toml"
    config.write_text(toy.config_text(".npz"), encoding="utf-8")
    directory = tmp_path / "fx"
    assert gpff("campaign", "init", directory, "--config", config)[0] == 0
    rc, out, _ = gpff("campaign", "next", directory)
    request = read_request(Path(out.strip()))
    measured = directory / "inbox" / f"{request.request_id}.measured.npz"
    error = np.zeros(request.reference.shape[0])  # (N,): the x axis only
    write_measurement(measured, Measurement(request.request_id, error, request.ts), unit="m")
    rc, _, err = gpff("campaign", "ingest", directory, measured)
    assert rc == 2 and "error" in err and "Traceback" not in err, err
    with Campaign.open(directory, readonly=True) as campaign:
        assert campaign.store.trial_count() == 0


def test_a_peak_error_above_max_error_on_the_second_axis_is_refused(tmp_path, gpff):
    config = tmp_path / "fx.toml"
    config.write_text(
        toy.config_text(".npz").replace('format = ".npz"', 'format = ".npz"\nmax_error = 1e-3'), encoding="utf-8"
    )
    directory = tmp_path / "fx"
    assert gpff("campaign", "init", directory, "--config", config)[0] == 0
    rc, out, _ = gpff("campaign", "next", directory)
    request = read_request(Path(out.strip()))
    error = np.zeros(request.reference.shape)
    error[10, 1] = 2e-3  # y only
    measured = directory / "inbox" / f"{request.request_id}.measured.npz"
    write_measurement(measured, Measurement(request.request_id, error, request.ts), unit="m", axes=request.axes)
    rc, _, err = gpff("campaign", "ingest", directory, measured)
    assert rc == 2 and "machine.max_error" in err and "0.002" in err, err
