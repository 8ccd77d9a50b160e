"""Benchmark: continuous learning at scale, a campaign holding 10⁶ appended estimates over 100 positions.

Problem: the campaign of examples/beam-campaign.toml (1-D, 2 parameters, 501 candidates, 3 GP restarts),
not run; 100 files of 10⁴ estimates each (seeded, at 100 distinct positions) appended with
``Campaign.append_file`` (the setup, timed), then a further file of 10⁴ rows.

Timed (one run each, wall time):

- append of the further file (``Campaign.append_file``: read, repeated-row check, insert, statistics);
- refit of the GPs (``Campaign.parameter_model`` of a freshly opened campaign: statistics read, fit);
- status: the first after the append (computed: refit included) and the kept one, in process and as
  ``gpff campaign status DIR`` in a new process (interpreter start-up and imports included).

Baselines measured in the same run, the code paths before store schema 4: the repeated-row check
that decodes every stored estimate (``Store.estimates``), and the refit on the decoded estimates
(``Campaign.training_data`` + ``ParameterModel.fit`` on 10⁶ rows).

Targets: append ≤ 2 s, refit ≤ 1 s, status ≤ 1 s.

Run: ``PYTHONPATH=src .venv/bin/python benchmarks/bench_continuous.py``
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from gpff.campaign.engine import Campaign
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


def timed(fn):
    t0 = time.perf_counter()
    value = fn()
    return time.perf_counter() - t0, value


def verdict(t: float, target: float) -> str:
    return f"≤ {target:g} s {'met' if t <= target else 'MISSED'}"


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        directory = folder / "campaign"
        Campaign.init(directory, EXAMPLE).close()
        files = [estimates_file(folder / f"op-{i:03d}.npz", i) for i in range(N_FILES)]
        t_setup = time.perf_counter()
        per_append = []
        with Campaign.open(directory) as c:
            for f in files:
                per_append.append(timed(lambda f=f: c.append_file(f))[0])
        t_setup = time.perf_counter() - t_setup
        for f in files:
            f.unlink()
        size = sum(p.stat().st_size for p in directory.glob(STORE_NAME + "*"))
        print(f"campaign: {EXAMPLE.name}, {N_FILES} x {ROWS_PER_FILE} = {N_FILES * ROWS_PER_FILE} estimates at ")
        print(
            f"  {N_POSITIONS} distinct positions; setup ({N_FILES} appends) {t_setup:.1f} s, one append "
            f"{per_append[0]:.3f} s (first) ... {per_append[-1]:.3f} s (last)"
        )
        print(f"  store: {size / 2**20:.1f} MiB ({size / (N_FILES * ROWS_PER_FILE):.0f} bytes per estimate)")

        further = estimates_file(folder / "further.npz", 10_000)
        with Campaign.open(directory) as c:
            t_append, n = timed(lambda: c.append_file(further))
        cli = [sys.executable, "-m", "gpff.cli", "campaign", "status", str(directory)]
        t_cli_first, _ = timed(lambda: subprocess.run(cli, check=True, stdout=subprocess.DEVNULL))  # computes, keeps
        t_cli_kept, _ = timed(lambda: subprocess.run(cli, check=True, stdout=subprocess.DEVNULL))
        with Campaign.open(directory) as c:
            t_stats, _ = timed(c.gp_statistics)  # the store's part of a refit: counts and statistics read
        with Campaign.open(directory) as c:
            t_fit, model = timed(c.parameter_model)
        with Campaign.open(directory) as c:  # computed as the first status after an append is (refit included)
            t_status_first, status = timed(lambda: compute_status(c))
        with Campaign.open(directory) as c:
            t_status_kept, _ = timed(c.status)

        # baselines: the code paths before schema 4, on the same store
        with Campaign.open(directory) as c:
            t_old_check, stored = timed(
                lambda: {np.concatenate([r.position, r.theta]).tobytes(): r.source for r in c.store.estimates()}
            )
            from gpff.campaign import factory

            def old_refit():
                x, y = c.training_data()
                gp = c.config.gp
                m = factory.build_parameter_model(gp, c.config.domain, c.config.seed, optimize=gp.optimize)
                return m.fit(x, y)

            t_old_fit, old_model = timed(old_refit)
        q = c.candidates
        mean_new, std_new = model.predict(q, return_std=True)
        mean_old, std_old = old_model.predict(q, return_std=True)
        size = sum(p.stat().st_size for p in directory.glob(STORE_NAME + "*"))
        total = N_FILES * ROWS_PER_FILE + n
        print(f"after a further file of {n} rows: {total} estimates, store {size / 2**20:.1f} MiB")
        print(f"  {'step':<52} {'time [s]':>9}  {'baseline [s]':>12}  {'ratio':>7}  target")
        print(
            f"  {'append a file of 10⁴ rows':<52} {t_append:>9.3f}  {t_old_check:>12.3f}  "
            f"{t_old_check / t_append:>7.1f}  {verdict(t_append, 2.0)}"
        )
        print("    baseline: the repeated-row check alone as before (every stored estimate decoded)")
        print(
            f"  {'refit the GPs (statistics of 100 positions)':<52} {t_fit:>9.3f}  {t_old_fit:>12.3f}  "
            f"{t_old_fit / t_fit:>7.1f}  {verdict(t_fit, 1.0)}"
        )
        print("    baseline: Campaign.training_data + ParameterModel.fit on the 10⁶ decoded estimates")
        print(f"    of which reading the statistics from the store: {t_stats:.3f} s (the rest: the hyperparameter fit)")
        for label, t in (
            ("status, first after the append (in process, refit)", t_status_first),
            ("status, kept (in process)", t_status_kept),
            ("gpff campaign status DIR, first (new process)", t_cli_first),
            ("gpff campaign status DIR, kept (new process)", t_cli_kept),
        ):
            print(f"  {label:<52} {t:>9.3f}  {'':>12}  {'':>7}  {verdict(t, 1.0)}")
        rel_mean = np.max(np.abs(mean_new - mean_old) / np.maximum(np.abs(mean_old), 1e-300))
        rel_std = np.max(np.abs(std_new - std_old) / std_old)
        print(
            f"  fit from statistics vs fit on the estimates: max relative difference over the candidates: "
            f"mean {rel_mean:.1e}, std {rel_std:.1e}; lml {model.log_marginal_likelihood_} vs "
            f"{old_model.log_marginal_likelihood_}"
        )
        print(f"  status: {len(status['hyperparameters'])} GP(s), next position {status['next_position']}")


if __name__ == "__main__":
    main()
