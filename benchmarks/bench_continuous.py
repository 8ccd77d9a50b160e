"""Benchmark: continuous learning at scale, a campaign holding 10⁶ appended estimates over 100 positions.

Problem: the campaign of examples/beam-campaign.toml (1-D, 2 parameters, 501 candidates, 3 GP restarts),
not run; 100 files of 10⁴ estimates each (seeded, at 100 distinct positions) appended with
``Campaign.append_file`` (the setup, timed), then further files of 10⁴ rows.

Timed (wall time, one run each; the import floors best of 3), as a user meets them:

- the floors: a bare interpreter, ``import gpff.campaign``, and what every status process imports
  (``gpff.cli``, the engine, the store: numpy and sqlite3), and ``gpff.gp`` (scikit-learn and scipy),
  which a status that must refit the GPs imports;
- the full hyperparameter search on the statistics (no fit kept yet), in process;
- append of a further file of 10⁴ rows (``Campaign.append_file``: read, repeated-row check, insert,
  statistics), in process;
- refit of the GPs after it (``Campaign.parameter_model`` of a freshly opened campaign: statistics
  read, the full hyperparameter search), compared with a fit from scratch; and a refit on unchanged
  statistics (the fit kept in the store, see gpff.campaign.refit);
- status computed (in process, and as ``gpff campaign status DIR`` in a new process: the case after
  a write through the library; every command that records something keeps the status);
- ``gpff campaign append DIR FILE`` as a new process (it refits and keeps the status; its parts
  measured above and the import of gpff.gp printed beside it), then
  ``gpff campaign status DIR`` (new process, and in process) right after it;
- ``gpff campaign append --no-refit DIR FILE`` (records only: no GP fit, no scikit-learn), new process;
- unappend of a file of 10⁴ rows (``Campaign.unappend_file``), in process.

Targets: append ≤ 2 s, refit ≤ 1 s, status ≤ 1 s (the stated targets of continuous learning, docs/operating.md); unappend ≤ 2 s (as append).

Run: ``PYTHONPATH=src .venv/bin/python benchmarks/bench_continuous.py``
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from gpff.campaign import factory
from gpff.campaign.engine import Campaign, repeated_measurements
from gpff.campaign.status import compute_status
from gpff.campaign.store import STORE_NAME

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "beam-campaign.toml"
N_POSITIONS, N_FILES, ROWS_PER_FILE = 100, 100, 10_000


def estimates_file(path: Path, seed: int) -> Path:
    """A file of ROWS_PER_FILE estimates at N_POSITIONS positions (m) on the candidate grid."""
    rng = np.random.default_rng(seed)
    sites = -0.25 + 0.005 * np.arange(N_POSITIONS)
    p = rng.choice(sites, size=ROWS_PER_FILE)
    theta = np.column_stack([0.157 + 2e-3 * np.cos(6 * p), 1.2e-5 * (1 + 0.5 * p**2)])
    theta += rng.normal(0.0, [1e-4, 1e-7], theta.shape)
    np.savez(path, positions=p[:, None], estimates=theta)
    return path


def timed(fn: Callable[[], Any]) -> tuple[float, Any]:
    t0 = time.perf_counter()
    value = fn()
    return time.perf_counter() - t0, value


def process(*args: str | Path) -> float:
    """Wall time of ``python -m gpff.cli ARGS`` (a new process), s."""
    return timed(
        lambda: subprocess.run(
            [sys.executable, "-m", "gpff.cli", *map(str, args)], check=True, stdout=subprocess.DEVNULL
        )
    )[0]


def floor(code: str) -> float:
    """Best of 3 wall times of ``python -c CODE``, s."""
    return min(timed(lambda: subprocess.run([sys.executable, "-c", code], check=True))[0] for _ in range(3))


def store_size(directory: Path) -> int:
    """Bytes of the store on disk (the SQLite file and its -wal and -shm files)."""
    return sum(p.stat().st_size for p in directory.glob(STORE_NAME + "*"))


def line(label: str, t: float, target: float | None = None) -> None:
    verdict = "" if target is None else f"≤ {target:g} s  {'met' if t <= target else 'MISSED'}"
    print(f"  {label:<66} {t:>8.3f}  {verdict}")


def main() -> None:
    warnings.simplefilter("ignore")  # the fit's warnings (noise variance at a bound) are no timing
    print(f"load average at the start (1, 5, 15 min): {os.getloadavg()} on {os.cpu_count()} CPUs")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        directory = folder / "campaign"
        Campaign.init(directory, EXAMPLE).close()
        per_append = []
        t_setup = time.perf_counter()
        with Campaign.open(directory) as c:
            for i in range(N_FILES):
                f = estimates_file(folder / f"op-{i:03d}.npz", i)
                t0 = time.perf_counter()
                c.append_file(f)
                per_append.append(time.perf_counter() - t0)
                f.unlink()
        t_setup = time.perf_counter() - t_setup
        size = store_size(directory)
        n0 = N_FILES * ROWS_PER_FILE
        print(
            f"campaign: {EXAMPLE.name}, {N_FILES} files x {ROWS_PER_FILE} = {n0} estimates at {N_POSITIONS} positions"
        )
        print(
            f"  setup ({N_FILES} appends) {t_setup:.1f} s, one append {per_append[0]:.3f} s (first) ... "
            f"{per_append[-1]:.3f} s (last)"
        )
        print(f"  store on disk: {size / 2**20:.1f} MiB ({size / n0:.0f} bytes per estimate)")

        print("import floors (new process, best of 3)                              time [s]")
        line("python -c pass (interpreter start-up)", floor("pass"))
        line('python -c "import gpff.campaign"', floor("import gpff.campaign"))
        line(
            "imports of every status process (gpff.cli, engine, store, status)",
            floor("import gpff.cli, gpff.campaign.cli, gpff.campaign.engine, gpff.campaign.status"),
        )
        t_gp_import = floor("import gpff.gp")
        line("import gpff.gp (scikit-learn, scipy: a status that refits)", t_gp_import)

        print(f"steps at {n0} estimates                                             time [s]  target")
        import gpff.campaign.refit  # noqa: F401  (imported by the first refit: no part of its time)

        with Campaign.open(directory) as c:
            _ = c.config  # the configuration parsed (status lines include it): no part of a refit
            t_full, _ = timed(c.parameter_model)
        line("refit, full search (no fit kept yet), in process", t_full, 1.0)

        further = estimates_file(folder / "further.npz", 10_000)
        with Campaign.open(directory) as c:
            t_append, n = timed(lambda: c.append_file(further))
        line(f"append a file of {n} rows (Campaign.append_file), in process", t_append, 2.0)
        with Campaign.open(directory) as c:
            _ = c.config
            t_refit, model = timed(c.parameter_model)  # the statistics changed: a full search
            stats = c.gp_statistics()
            assert stats is not None  # past FIT_FROM_ROWS_LIMIT
            cfg = c.config
            scratch = factory.build_parameter_model(cfg.gp, cfg.domain, cfg.seed, optimize=True)
            scratch = scratch.fit_statistics(repeated_measurements(stats))
            same = model.log_marginal_likelihood_.tolist() == scratch.log_marginal_likelihood_.tolist()
        line("refit after the append (statistics changed: full search), in process", t_refit, 1.0)
        print(f"    the same as a fit from scratch on the same statistics, bit for bit: {same}")
        with Campaign.open(directory) as c:
            _ = c.config
            t_reuse, _ = timed(c.parameter_model)
        line("refit, statistics unchanged (the kept fit, no search), in process", t_reuse, 1.0)
        with Campaign.open(directory) as c:
            t_status_in, status = timed(lambda: compute_status(c))
        line("status computed (fresh open; the kept fit, decision, posterior), in process", t_status_in, 1.0)
        t_cli_computed = process("campaign", "status", directory)
        line(
            "gpff campaign status DIR, computed (new process; the kept fit; keeps it: after a library write)",
            t_cli_computed,
            1.0,
        )
        t_cli_kept = process("campaign", "status", directory)
        line("gpff campaign status DIR, kept (new process)", t_cli_kept, 1.0)
        third = estimates_file(folder / "third.npz", 10_002)
        with Campaign.open(directory) as c:
            k = c.append_file(third)
        with Campaign.open(directory) as c:
            t_status_first, _ = timed(lambda: compute_status(c))
        line("status, first after a Campaign.append_file (full search included), in process", t_status_first, 1.0)

        second = estimates_file(folder / "second.npz", 10_001)
        t_cli_append = process("campaign", "append", directory, second)
        line(
            f"gpff campaign append DIR FILE ({ROWS_PER_FILE} rows; refits, keeps the status), new process",
            t_cli_append,
            2.0,
        )
        parts = t_gp_import + t_append + t_refit + t_status_in
        print(
            f"    its parts: import gpff.gp {t_gp_import:.3f} + append {t_append:.3f} + refit {t_refit:.3f} "
            f"+ status {t_status_in:.3f} = {parts:.3f} s (the interpreter, numpy and the store's close besides)"
        )
        t_cli_after = process("campaign", "status", directory)
        line("gpff campaign status DIR right after it (new process)", t_cli_after, 1.0)
        with Campaign.open(directory, readonly=True) as c:
            t_status_after, _ = timed(c.status)
        line("status right after it, in process (Campaign.open + status)", t_status_after, 1.0)

        fourth = estimates_file(folder / "fourth.npz", 10_003)
        t_cli_record = process("campaign", "append", "--no-refit", directory, fourth)
        line(
            f"gpff campaign append --no-refit DIR FILE ({ROWS_PER_FILE} rows; records only), new process",
            t_cli_record,
            2.0,
        )

        with Campaign.open(directory) as c:
            t_unappend, m = timed(lambda: c.unappend_file(second))
        line(f"unappend a file of {m} rows (Campaign.unappend_file), in process", t_unappend, 2.0)
        size = store_size(directory)
        total = n0 + n + k + m + ROWS_PER_FILE
        print(f"store on disk at the end: {size / 2**20:.1f} MiB, {total} estimates ({m} withdrawn)")
        print(f"status: {len(status['hyperparameters']['parameters'])} GP(s), next position {status['next_position']}")
        print(f"load average at the end (1, 5, 15 min): {os.getloadavg()}")


if __name__ == "__main__":
    main()
