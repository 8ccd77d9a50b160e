"""gpff.parallel.map_tasks on a Dask cluster: a ``distributed.LocalCluster`` of two worker processes on
the loopback interface gives the serial results bit for bit, also when a worker is killed mid-sweep
(the scheduler runs its tasks again), and bad or unanswered addresses fail at once with a clear error.

Dask is a test dependency (the ``test`` extra pulls in the ``dask`` extra): nothing here is skipped.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import socket
import sys

import dask
import distributed
import numpy as np
import pytest

from dask_tasks import fails_on_two, seeded_draw, slow_draw  # tests/dask_tasks.py: the tasks sent by value
from gpff.cases.cs1.config import CS1Config
from gpff.cases.cs1.sweep import SweepData, run_sweep
from gpff.cases.cs2 import CS2Config
from gpff.cases.cs2.evaluation import evaluate_positions
from gpff.cases.study.design.config import DesignStudyConfig
from gpff.cases.study.design.study import run_design_study
from gpff.cli import main
from gpff.parallel import DASK_MISSING, check_scheduler, check_scheduler_address, map_tasks


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as local:
        yield local


@pytest.fixture(scope="module")
def client(cluster):
    """A client of the test's own, to look at the workers (map_tasks opens and closes its own)."""
    with distributed.Client(cluster, set_as_default=False) as own:
        yield own


@pytest.fixture
def nobody_listens() -> str:
    """A loopback address with no scheduler behind it (a port just freed), and a 1 s connect timeout."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        yield f"tcp://127.0.0.1:{port}"


def assert_same_sweep(a: SweepData, b: SweepData) -> None:
    for name in SweepData.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_the_design_study_on_the_cluster_equals_the_serial_study(cluster) -> None:
    small = DesignStudyConfig(cs1=dataclasses.replace(CS1Config(), evaluation_step=0.05), runs=2, seed=3)
    remote = run_design_study(small, scheduler=cluster.scheduler_address)
    serial = run_design_study(small)
    np.testing.assert_array_equal(remote.errors, serial.errors)
    plain = {k: v for k, v in serial.metrics.items() if k not in ("timings_s", "runtime_s")}
    assert {k: v for k, v in remote.metrics.items() if k not in ("timings_s", "runtime_s")} == plain


def test_seeded_tasks_on_the_cluster_equal_the_serial_run_in_task_order(cluster) -> None:
    seeds = [7, 3, 11, 0, 5, 9, 2]
    seen: list[int] = []
    remote = map_tasks(seeded_draw, seeds, scheduler=cluster.scheduler_address, progress=seen.append)
    assert seen == list(range(1, len(seeds) + 1))
    for seed, value in zip(seeds, remote):
        np.testing.assert_array_equal(value, np.random.default_rng(seed).standard_normal(5))
    for a, b in zip(remote, map_tasks(seeded_draw, seeds)):
        np.testing.assert_array_equal(a, b)


def test_cs1_sweep_on_the_cluster_equals_the_serial_sweep_bit_for_bit(cluster) -> None:
    config = CS1Config()
    positions = np.array([-0.25, -0.13, -0.02, 0.05, 0.17, 0.25])  # m
    done: list[int] = []
    remote = run_sweep(config, positions, scheduler=cluster.scheduler_address, progress=done.append)
    serial = run_sweep(config, positions)
    assert_same_sweep(remote, serial)
    np.testing.assert_array_equal(remote.positions, positions)
    assert done[-1] == positions.size and done == sorted(done)


def test_cs2_evaluation_on_the_cluster_equals_the_serial_one(cluster) -> None:
    config = dataclasses.replace(
        CS2Config(), n_trials=6, data_trials=(4, 6), eval_trials=2, test_positions=((0.63, -0.37), (-0.71, 0.52))
    )
    tests = config.test_positions_m
    given = [{"position_independent": np.array([4.1, 1.0, 1.6, 3.0, -1e-8])} for _ in tests]
    remote = evaluate_positions(config, tests, given, scheduler=cluster.scheduler_address)
    serial = evaluate_positions(config, tests, given)
    for a, b in zip(remote, serial):
        np.testing.assert_array_equal(a.position_m, b.position_m)
        assert a.theta.keys() == b.theta.keys()
        for name in a.theta:
            np.testing.assert_array_equal(a.theta[name], b.theta[name])
            np.testing.assert_array_equal(a.measured_trials_2norm[name], b.measured_trials_2norm[name])
            np.testing.assert_array_equal(a.noise_free_error[name], b.noise_free_error[name])


def test_tasks_are_passed_as_they_are_even_tuples_that_start_with_a_callable(cluster) -> None:
    tasks = [(np.sqrt, 4.0), [abs, -1], {"a": (len, [1, 2])}]
    assert map_tasks(repr, tasks, scheduler=cluster.scheduler_address) == [repr(t) for t in tasks]


def test_a_failing_task_is_reraised_naming_the_task(cluster) -> None:
    with pytest.raises(ValueError, match="two is refused") as info:
        map_tasks(fails_on_two, [1, 2, 3], scheduler=cluster.scheduler_address)
    assert any("task 1 of 3" in note and "fails_on_two(2)" in note for note in info.value.__notes__)


def test_a_worker_killed_mid_sweep_is_retried_and_the_result_is_unchanged(cluster, client) -> None:
    seeds = list(range(12))  # 12 tasks of 0.5 s on 2 workers
    client.wait_for_workers(2, timeout=60)
    pids = client.run(os.getpid)  # worker address -> its process id
    killed: list[tuple[str, tuple[str, ...]]] = []

    def kill_a_busy_worker(done: int) -> None:
        if done == 2 and not killed:
            busy = {w: keys for w, keys in client.processing().items() if keys}
            worker, keys = next(iter(busy.items()))
            killed.append((worker, tuple(keys)))
            os.kill(pids[worker], signal.SIGKILL)

    remote = map_tasks(slow_draw, seeds, scheduler=cluster.scheduler_address, progress=kill_a_busy_worker)
    assert killed, "no worker was killed"
    worker, lost = killed[0]
    assert any(str(k).startswith("slow_draw") for k in lost), f"the killed worker ran none of the sweep's tasks: {lost}"
    assert len(remote) == len(seeds)
    for seed, value in zip(seeds, remote):  # what slow_draw gives in this process, without the wait
        np.testing.assert_array_equal(value, np.random.default_rng(seed).standard_normal(3))
    client.wait_for_workers(2, timeout=60)  # the nanny restarted it: a new process
    assert pids[worker] not in client.run(os.getpid).values()


@pytest.mark.parametrize(
    "address",
    [
        "127.0.0.1:8786",
        "http://127.0.0.1:8786",
        "tcp://127.0.0.1",
        "tcp://:8786",
        "tcp://127.0.0.1:99999",
        "tcp://127.0.0.1:0",
        "",
        8786,
    ],
)
def test_a_malformed_address_is_refused_naming_the_option(address: object) -> None:
    with pytest.raises(ValueError, match="--scheduler"):
        map_tasks(seeded_draw, [1], scheduler=address)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="--scheduler"):
        check_scheduler_address(address)


def test_scheduler_addresses_that_dask_prints_are_accepted() -> None:
    for address in ("tcp://127.0.0.1:8786", "tls://scheduler.example.org:8786", "tcp://[::1]:8786", "inproc://x/1/2"):
        assert check_scheduler_address(address) == address


def test_no_scheduler_answering_is_a_connection_error_after_the_timeout(nobody_listens: str) -> None:
    with pytest.raises(ConnectionError, match=f"no Dask scheduler answered at {nobody_listens}.*dask scheduler"):
        map_tasks(seeded_draw, [1, 2], scheduler=nobody_listens)
    with pytest.raises(ConnectionError, match="--scheduler"):
        check_scheduler(nobody_listens)


def test_without_dask_the_error_says_to_install_the_extra(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed now raises ImportError
    with pytest.raises(ImportError) as info:
        map_tasks(seeded_draw, [1], scheduler="tcp://127.0.0.1:8786")
    assert str(info.value) == DASK_MISSING and 'pip install "gpff[dask]"' in DASK_MISSING
    assert map_tasks(seeded_draw, [1])[0].shape == (5,)  # without a scheduler Dask is not needed


def test_cli_refuses_a_bad_scheduler_before_writing_anything(tmp_path, capsys, nobody_listens: str) -> None:
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as info:
        main(["cs1", "--out", str(out), "--scheduler", "http://127.0.0.1:8786"])
    assert info.value.code == 2 and "--scheduler" in capsys.readouterr().err
    assert main(["cs1", "--out", str(out), "--jobs", "2", "--scheduler", "tcp://127.0.0.1:8786"]) == 2
    assert "give one of them" in capsys.readouterr().err
    for command in ("cs1", "cs2"):
        assert main([command, "--quick", "--out", str(out), "--scheduler", nobody_listens]) == 2
        assert f"no Dask scheduler answered at {nobody_listens}" in capsys.readouterr().err
    assert not out.exists()
