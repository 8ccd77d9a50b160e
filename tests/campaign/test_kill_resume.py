"""Crash safety: a campaign killed with SIGKILL at any moment resumes exactly where it stopped.

test_run_killed_at_random_moments_resumes_exactly does at least KILLS = 20 real kills:
``python -m gpff.cli campaign run DIR`` is started and SIGKILLed after a seeded random
delay (see _kill_repeatedly: mostly while it runs trials and makes decisions, one kill in
four during its start-up; the timings come from an uninterrupted run measured first). A
run that finishes before its delay is not counted as a kill; its campaign is complete, as
is one killed after its last trial (a run would write nothing more), and a fresh campaign
directory is started. After every kill the store must open and be consistent (every
position's trials contiguous, GP data only for complete positions). Every campaign is then
run to completion and its store compared with the uninterrupted run's: every row of every
table (Store.dump()) equal — decisions with their δ(p) and hyperparameters, trials with θ,
signals and norms, estimates, meta but the random campaign id — so no trial was lost or duplicated, and the GP refits
and MI decisions after a restart are bit-for-bit those of an uninterrupted process. The
uninterrupted run uses one BLAS thread, the killed ones the default: decisions do not
depend on the thread count.

The init tests kill ``Store.create`` at every one of its statements, and the real
``gpff campaign init`` at random moments: afterwards there is either no store or a complete
one, and a new init succeeds.
"""

from __future__ import annotations

import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from gpff.campaign.engine import Campaign
from gpff.campaign.store import SCHEMA_VERSION, STORE_NAME, Store
from gpff.signals_io import Measurement, read_request, write_measurement

KILLS = 20
#: Somewhat more work than the template, so that more kills land in trials and decisions.
LONGER = {
    "trials = 3": "trials = 4",
    "data_trials = [2, 3]": "data_trials = [3, 4]",
    "n_positions = 5": "n_positions = 8",
}
TRIALS_PER_POSITION = 4
N_TRIALS = 8 * TRIALS_PER_POSITION


def _run(directory: Path, env: dict[str, str] | None = None) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "gpff.cli", "campaign", "run", str(directory)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=env,
    )


def _finish(proc: subprocess.Popen[bytes]) -> None:
    _, err = proc.communicate()
    assert proc.returncode == 0, err.decode()


def _wait_until_store_opened(proc: subprocess.Popen[bytes], directory: Path, timeout: float = 300.0) -> float:
    """Wait until the run has started up and opened the store; returns the time waited, s.

    The store is in WAL mode: its -shm file exists while a connection is open (the last
    connection to close removes it, as this test's connections do between runs).
    """
    shm, start = directory / f"{STORE_NAME}-shm", time.monotonic()
    while not shm.exists() and proc.poll() is None:
        assert time.monotonic() - start < timeout, "campaign run did not open its store"
        time.sleep(0.002)
    return time.monotonic() - start


def _uninterrupted(directory: Path, config: Path, store_dump) -> tuple[dict, float, float]:
    """The reference store, the run's start-up time (until the store is open) and its work time, s."""
    Campaign.init(directory, config).close()
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    proc = _run(directory, env)
    startup = _wait_until_store_opened(proc, directory)
    opened = time.monotonic()
    _finish(proc)
    return store_dump(directory, campaign_id=False), startup, time.monotonic() - opened


def _killed_after(proc: subprocess.Popen[bytes], delay: float) -> bool:
    """SIGKILL ``proc`` after ``delay`` s; True if it was killed, False if it had finished."""
    try:
        proc.wait(timeout=delay)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    proc.stderr.close()  # type: ignore[union-attr]
    if proc.returncode == -signal.SIGKILL:
        return True
    assert proc.returncode == 0, f"campaign run failed with status {proc.returncode}"
    return False


def _consistent_trial_count(directory: Path, trials_per_position: int) -> int:
    """Open the store after a kill, check its invariants and return its number of trials."""
    with Store.open(directory) as store:
        decisions, trials, estimates = store.decisions(), store.trials(), store.estimates()
    assert [d.step for d in decisions] == list(range(len(decisions)))
    for d in decisions:
        mine = [t.trial for t in trials if t.step == d.step]
        assert mine == list(range(len(mine))) and len(mine) <= trials_per_position
        assert len(mine) == trials_per_position or d.step == decisions[-1].step
    complete = {t.step for t in trials if t.trial == trials_per_position - 1}
    assert {e.step for e in estimates} == complete
    return len(trials)


def _kill_repeatedly(new_campaign, startup: float, work: float) -> tuple[list[Path], list[int]]:
    """Start and SIGKILL ``campaign run`` until KILLS real kills; returns the campaigns and the trials at each kill.

    Seeded random delays. Most of a run is Python start-up, so three kills in four wait
    until the run has opened its store and then a delay up to 1.2 times the work still to
    do (from the uninterrupted run); every fourth kill comes after a delay between 0.3 s
    and the start-up time, from the start of the process. When a machine busy with other
    work runs slower than it did for the reference, kills that find no new trial double
    the next delays (up to 64 times), so that the kills still reach into the run.
    """
    rng = np.random.default_rng(20240607)
    campaigns: list[Path] = []
    at_kill: list[int] = []
    done: int | None = None  # trials of the current campaign; None: it has finished
    stretch = 1.0  # doubles after each kill that found no new trial: a loaded machine runs slower than the reference
    while len(at_kill) < KILLS:
        if done is None or done == N_TRIALS:  # killed after its last trial: nothing is left to write
            campaigns.append(new_campaign(len(campaigns)))
            done = 0
        proc = _run(campaigns[-1])
        if len(at_kill) % 4 == 3:
            delay = rng.uniform(0.3, max(startup, 0.4))
        else:
            delay = stretch * rng.uniform(0.0, 1.2 * work * (1 - done / N_TRIALS) + 0.02)
            _wait_until_store_opened(proc, campaigns[-1])
        before = done
        if _killed_after(proc, delay):
            done = _consistent_trial_count(campaigns[-1], TRIALS_PER_POSITION)
            at_kill.append(done)
            stretch = 1.0 if done > before else min(2.0 * stretch, 64.0)
        else:
            done, stretch = None, 1.0
    if done is not None and done < N_TRIALS:
        _finish(_run(campaigns[-1]))
    return campaigns, at_kill


def test_run_killed_at_random_moments_resumes_exactly(tmp_path, campaign_config, store_dump):
    config = campaign_config(replace=LONGER)
    reference, startup, work = _uninterrupted(tmp_path / "reference", config, store_dump)
    assert len(reference["trials"]) == N_TRIALS

    def new_campaign(i: int) -> Path:
        Campaign.init(tmp_path / f"killed-{i}", config).close()
        return tmp_path / f"killed-{i}"

    campaigns, at_kill = _kill_repeatedly(new_campaign, startup, work)
    for directory in campaigns:
        assert store_dump(directory, campaign_id=False) == reference, f"{directory.name} differs from the reference"
    print(
        f"{len(at_kill)} kills over {len(campaigns)} campaigns (start-up {startup:.2f} s, work {work:.2f} s); "
        f"trials recorded at the kills: {at_kill}"
    )
    assert len(at_kill) >= KILLS and any(0 < n < N_TRIALS for n in at_kill), at_kill


#: A program that runs {call} and SIGKILLs itself at the k-th line (0-based, argv[1]) executed in code that
#: TRACED(code) accepts (set up by {setup}); with k < 0 it runs to the end and prints, as its last line of
#: output, "traced:" and the function name of every traced line. Exit status: the call's.
_KILL_AT_LINE = """
import os, signal, sys
{setup}
k, seen = int(sys.argv[1]), []
def tracer(frame, event, arg):
    return local if TRACED(frame.f_code) else None
def local(frame, event, arg):
    if event == "line":
        if len(seen) == k:
            os.kill(os.getpid(), signal.SIGKILL)
        seen.append(frame.f_code.co_name)
    return local
sys.settrace(tracer)
{call}
sys.settrace(None)
if k < 0:
    print("traced:", *seen)
sys.exit(status)
"""

#: Kills Store.create at its k-th executed line.
_KILL_CREATE = _KILL_AT_LINE.format(
    setup="from gpff.campaign.store import Store\nTRACED = lambda code: code is Store.create.__func__.__code__",
    call="Store.create(sys.argv[2], {'config': 'x = 1'}).close(); status = 0",
)


def _complete_or_absent(directory: Path) -> bool:
    """True if a complete store exists, False if none; anything else fails."""
    if not (directory / STORE_NAME).exists():
        return False
    with Store.open(directory) as store:
        meta = store.meta()
        assert meta["schema_version"] == str(SCHEMA_VERSION) and meta["config"]
        assert store.dump().keys() == {
            "appended_files",
            "decisions",
            "estimates",
            "meta",
            "position_statistics",
            "requests",
            "trials",
            "withdrawals",
            "withdrawn_estimates",
        }
    return True


def test_store_create_killed_at_every_statement_leaves_no_store_or_a_complete_one(tmp_path):
    k, outcomes = 0, []
    while True:
        directory = tmp_path / f"create-{k}"
        proc = subprocess.run([sys.executable, "-c", _KILL_CREATE, str(k), str(directory)], capture_output=True)
        if proc.returncode == 0:
            assert _complete_or_absent(directory)
            break
        assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()
        outcomes.append(_complete_or_absent(directory))
        if not outcomes[-1]:  # a later init in the same directory succeeds despite the leftovers
            Store.create(directory, {"config": "x = 1"}).close()
            assert _complete_or_absent(directory)
        k += 1
    assert k >= 8 and not outcomes[0] and False in outcomes and outcomes[-1], outcomes


def test_cli_init_killed_at_random_moments(tmp_path, campaign_config):
    config = campaign_config()
    rng = np.random.default_rng(3)
    start = time.monotonic()
    subprocess.run(
        [sys.executable, "-m", "gpff.cli", "campaign", "init", str(tmp_path / "timed"), "--config", str(config)],
        check=True,
        capture_output=True,
    )
    duration = time.monotonic() - start
    for i in range(4):
        directory = tmp_path / f"init-{i}"
        proc = subprocess.Popen(
            [sys.executable, "-m", "gpff.cli", "campaign", "init", str(directory), "--config", str(config)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            proc.wait(timeout=rng.uniform(0.3, duration))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        assert proc.returncode in (0, -signal.SIGKILL)
        if not _complete_or_absent(directory):
            Campaign.init(directory, config).close()
        with Campaign.open(directory) as campaign:
            assert campaign.config.text == config.read_text(encoding="utf-8")


def test_run_shows_progress_on_a_terminal(tmp_path, campaign_config, gpff, monkeypatch):
    class Terminal:
        def __init__(self) -> None:
            self.text = ""

        def isatty(self) -> bool:
            return True

        def write(self, s: str) -> None:
            self.text += s

        def flush(self) -> None:
            pass

    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    directory = tmp_path / "c"
    assert gpff("campaign", "init", directory, "--config", campaign_config())[0] == 0
    rc, out, _ = gpff("campaign", "run", directory)
    assert rc == 0 and "campaign finished: 5 positions, 15 trials" in out
    assert "15/15" in terminal.text and "position 5/5" in terminal.text and terminal.text.endswith("\n")


def test_the_store_records_every_trial_and_decision(tmp_path, campaign_config):
    """What a resumed campaign relies on: every trial and design decision is in the store."""
    from gpff.design import TIE_RTOL

    with Campaign.init(tmp_path / "c", campaign_config()) as campaign:
        campaign.run(campaign.machine())
        decisions, trials = campaign.store.decisions(), campaign.store.trials()
        n_candidates, n_samples, psi = campaign.candidates.shape[0], campaign.reference_signal.shape[0], campaign.psi
        assert len(campaign.store.estimates()) == 5 * 2  # data_trials = [2, 3] at 5 positions
    assert decisions[0].strategy == "sequential_mi:initial" and decisions[0].deltas is None
    for k, d in enumerate(decisions[1:], start=1):  # MI decisions: δ(p) of every candidate, NaN where measured
        assert d.deltas.shape == (n_candidates,) and int(np.isnan(d.deltas).sum()) == k
        assert d.deltas[d.candidate_index] >= (1 - TIE_RTOL) * np.nanmax(d.deltas)
        np.testing.assert_allclose(d.gain, 0.5 * np.log(d.deltas[d.candidate_index]), rtol=1e-12)
        assert d.hyperparameters["optimized"] is (k >= 2)  # refitted from min_positions_to_fit = 2 positions
        assert len(d.hyperparameters["parameters"]) == 2
    assert [(t.step, t.trial) for t in trials] == [(s, j) for s in range(5) for j in range(3)]
    for prev, t in zip([None, *trials], trials):
        np.testing.assert_array_equal(t.position, decisions[t.step].position)
        assert t.feedforward.shape == t.error.shape == (n_samples,)
        theta = np.zeros(2) if t.trial == 0 else prev.theta_after
        np.testing.assert_array_equal(t.theta_before, theta)
        np.testing.assert_array_equal(t.feedforward, psi @ t.theta_before)  # f = Ψ θ, N
        assert t.error_2norm == np.linalg.norm(t.error) and t.error_peak == np.max(np.abs(t.error))


#: Kills `gpff campaign ingest DIR FILE` at its k-th line executed in the file exchange, the engine or the store.
_KILL_INGEST = _KILL_AT_LINE.format(
    setup="import gpff.campaign.exchange as x, gpff.campaign.engine as e, gpff.campaign.store as s\n"
    "import gpff.campaign.store_history as h, gpff.campaign.trials as tr, gpff.campaign.store_stats as st\n"
    "from gpff.cli import main\n"
    "TRACED = lambda code: code.co_filename in (x.__file__, e.__file__, tr.__file__, s.__file__, h.__file__)",
    call="status = main(['campaign', 'ingest', sys.argv[2], sys.argv[3]])",
)
#: Functions whose lines make up the commit of an ingested trial (entered from Campaign.record).
_COMMIT = {"transaction", "_transaction", "_atomic", "_exec", "add_trial", "mark_request_done", "add_estimates"}


def _campaign_before_its_last_ingest_at_a_position(directory: Path, config: Path) -> str:
    """A file-exchange campaign with trials 1, 2 of its first position ingested and trial 3 measured.

    Returns the name of the measured file of trial 3 in DIR/inbox; its ingest records the trial,
    marks its request done and adds the position's GP estimates, in one transaction.
    """
    rng = np.random.default_rng(5)
    with Campaign.init(directory, config) as campaign:
        for trial in range(3):
            request = read_request(campaign.next_request())
            path = directory / "inbox" / f"{request.request_id}.measured.npz"
            error = rng.normal(0.0, 1e-6, request.n_samples)
            write_measurement(path, Measurement(request.request_id, error, request.ts))
            if trial < 2:
                campaign.ingest(path)
    return path.name


def _ingest_killed_at(k: int, base: Path, measured: str, directory: Path) -> subprocess.CompletedProcess[str]:
    shutil.copytree(base, directory)
    measured_path = directory / "inbox" / measured
    return subprocess.run(
        [sys.executable, "-c", _KILL_INGEST, str(k), str(directory), str(measured_path)], capture_output=True, text=True
    )


def test_ingest_killed_at_any_line_records_the_trial_whole_or_not_at_all(
    tmp_path, campaign_config, gpff, store_dump, user_error
):
    base = tmp_path / "base"
    measured = _campaign_before_its_last_ingest_at_a_position(base, campaign_config("fx.toml", ".npz"))
    before = store_dump(base)
    counted = _ingest_killed_at(-1, base, measured, tmp_path / "uninterrupted")
    assert counted.returncode == 0, counted.stderr
    after, lines = store_dump(tmp_path / "uninterrupted"), counted.stdout.splitlines()[-1].split()[1:]
    assert len(after["trials"]) == 3 and [r[4] for r in after["requests"]] == ["done"] * 3
    assert len(after["estimates"]) == len(before["estimates"]) + 2
    # seeded: kills inside the commit, anywhere else, at the first and last lines, and on either side of
    # the COMMIT statement (the last line of _transaction)
    rng = np.random.default_rng(20240611)
    commit = [i for i, name in enumerate(lines) if name in _COMMIT and i >= lines.index("transaction")]
    boundary = max(i for i in commit if lines[i] == "_transaction")
    ks = {
        0,
        len(lines) - 1,
        *range(boundary - 1, boundary + 3),
        *rng.choice(commit, size=min(6, len(commit)), replace=False),
        *rng.choice(len(lines), size=4, replace=False),
    }
    outcomes = []
    for k in sorted(int(k) for k in ks):
        directory = tmp_path / f"killed-{k}"
        proc = _ingest_killed_at(k, base, measured, directory)
        assert proc.returncode == -signal.SIGKILL, (k, proc.stderr)
        state = store_dump(directory)
        assert state in (before, after), f"ingest killed at line {k} ({lines[k]}) left a partial trial"
        outcomes.append(state == after)
        rc, out, err = gpff("campaign", "ingest", directory, directory / "inbox" / measured)
        if outcomes[-1]:
            user_error(rc, err, "already ingested")
        else:
            assert rc == 0 and "ingested trial 3" in out, err
        assert store_dump(directory) == after
    print(
        f"{len(ks)} kills of ingest over {len(lines)} traced lines ({len(commit)} in the commit): committed {outcomes}"
    )
    assert True in outcomes and False in outcomes


#: Kills `gpff campaign <command> ...` at its k-th line executed in the append/unappend code, the engine or the store.
_KILL_APPEND = _KILL_AT_LINE.format(
    setup="import gpff.campaign.appended as a, gpff.campaign.engine as e, gpff.campaign.store as s\n"
    "import gpff.campaign.store_history as h, gpff.campaign.trials as tr, gpff.campaign.store_stats as st\n"
    "from gpff.cli import main\n"
    "TRACED = lambda code: code.co_filename in (a.__file__, e.__file__, tr.__file__, s.__file__, h.__file__, st.__file__)",
    call="status = main(['campaign', *sys.argv[2:]])",
)


def _killed_command_at(k: int, base: Path, directory: Path, *args: str) -> subprocess.CompletedProcess[str]:
    shutil.copytree(base, directory)
    argv = [a.replace("{DIR}", str(directory)) for a in args]
    return subprocess.run([sys.executable, "-c", _KILL_APPEND, str(k), *argv], capture_output=True, text=True)


def _all_or_nothing(tmp_path: Path, base: Path, name: str, args: tuple[str, ...], dump_store, seed: int) -> list[bool]:
    """Kill the command at the first, the last and seeded lines (all in the commit among them); returns committed?"""

    def store_dump(directory: Path) -> dict:  # the time of a withdrawal differs from run to run
        dump = dump_store(directory)
        dump["withdrawals"] = [(r[0], "<time>", *r[2:]) for r in dump.get("withdrawals", [])]
        return dump

    before = store_dump(base)
    counted = _killed_command_at(-1, base, tmp_path / f"{name}-uninterrupted", *args)
    assert counted.returncode == 0, counted.stderr
    after, lines = store_dump(tmp_path / f"{name}-uninterrupted"), counted.stdout.splitlines()[-1].split()[1:]
    assert after != before
    rng = np.random.default_rng(seed)
    first = lines.index("transaction") if "transaction" in lines else lines.index("_atomic")
    boundary = max(i for i, n in enumerate(lines) if n == "_transaction")
    ks = {0, len(lines) - 1, *range(boundary - 1, boundary + 3), *rng.choice(range(first, len(lines)), size=6)}
    ks |= {int(k) for k in rng.choice(len(lines), size=4, replace=False)}
    outcomes = []
    for k in sorted(int(k) for k in ks):
        directory = tmp_path / f"{name}-killed-{k}"
        proc = _killed_command_at(k, base, directory, *args)
        assert proc.returncode == -signal.SIGKILL, (k, proc.stderr)
        state = store_dump(directory)
        assert state in (before, after), f"{name} killed at line {k} ({lines[k]}) left a partial change"
        outcomes.append(state == after)
        with Store.open(directory) as store:  # a killed command leaves a store that opens and reads
            store.estimates()
    return outcomes


def test_append_and_unappend_killed_at_any_line_change_all_or_nothing(tmp_path, campaign_config, store_dump):
    base = tmp_path / "base"
    with Campaign.init(base, campaign_config()) as campaign:
        campaign.run(campaign.machine())
    estimates = tmp_path / "est.csv"
    estimates.write_text("0.012,0.157,1.1e-5\n0.014,0.158,1.2e-5\n0.016,0.159,1.3e-5\n")
    appended = _all_or_nothing(tmp_path, base, "append", ("append", "{DIR}", str(estimates)), store_dump, 11)
    assert True in appended and False in appended, appended
    shutil.rmtree(base / "report", ignore_errors=True)
    with Campaign.open(base) as campaign:
        campaign.append_file(estimates)
    unappended = _all_or_nothing(
        tmp_path, base, "unappend", ("unappend", "{DIR}", "--file", str(estimates)), store_dump, 12
    )
    assert True in unappended and False in unappended, unappended
    print(f"append kills committed: {appended}; unappend kills committed: {unappended}")


def test_append_upgrading_a_schema_3_store_killed_at_any_line_all_or_nothing(tmp_path, campaign_config, store_dump):
    """The upgrade to schema 4 (row keys computed, position statistics filled) commits with the append or not at all."""
    base = tmp_path / "base"
    with Campaign.init(base, campaign_config()) as campaign:
        campaign.append_estimates(
            np.array([[0.01], [0.02], [0.01]]), np.array([[0.157, 1e-5], [0.158, 1.1e-5]] * 2)[:3]
        )
    db = sqlite3.connect(base / STORE_NAME)  # the store as gpff wrote it with schema 3
    db.execute("DROP INDEX estimates_row_key")
    db.execute("DROP TABLE position_statistics")
    db.execute("ALTER TABLE estimates DROP COLUMN row_key")
    db.execute("UPDATE meta SET value = '3' WHERE key = 'schema_version'")
    db.commit()
    db.close()
    estimates = tmp_path / "est.csv"
    estimates.write_text("0.012,0.157,1.1e-5\n0.01,0.158,1.2e-5\n")
    appended = _all_or_nothing(tmp_path, base, "append-3", ("append", "{DIR}", str(estimates)), store_dump, 13)
    assert True in appended and False in appended, appended
    with Store.open(tmp_path / "append-3-uninterrupted") as store:
        assert store.meta()["schema_version"] == str(SCHEMA_VERSION) and store.position_statistics().n_total == 5
