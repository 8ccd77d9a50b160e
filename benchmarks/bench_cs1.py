"""Benchmark: ``gpff cs1`` end to end, and how its cost grows with the evaluation and training positions.

Run: ``PYTHONPATH=src .venv/bin/python benchmarks/bench_cs1.py``

1. ``gpff cs1 --out DIR`` (the article's set-up, docs/cs1.md) as a new process: its wall time (interpreter
   start-up, imports and the report included), its phases from ``metrics.json`` → ``timings_s`` (learning
   and design, the evaluation sweep at 501 positions, the report) and its peak memory (maximum resident
   set size of the process).
2. Cost versus the number of evaluation positions: the evaluation sweep (``gpff.cases.cs1.sweep.run_sweep``,
   what the study runs after learning; the learning does not depend on this number) at 51, 101 and 201
   positions over the beam (evaluation steps 10, 5 and 2.5 mm), in this process, and at 501 (1 mm) the
   command's own sweep of section 1.
3. Cost versus the number of training positions: ``run_cs1`` with ``grid`` and ``n_positions`` set to 3, 5,
   9 and 15 positions (equidistant grid from -240 mm to 0 rounded to 1 mm, and as many MI positions per
   kernel; every kernel compared as by default), evaluated at 51 positions (``CS1Config.quick``); the
   learning-and-design phase is the one that grows.

For 2 and 3: a table of time versus size and the fitted exponent b of time ≈ a·size^b (least squares on
log time against log size). There is no baseline: no other implementation of the study exists to run.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from _common import fitted_exponent
from gpff.cases.cs1.config import CS1Config
from gpff.cases.cs1.study import run_cs1
from gpff.cases.cs1.sweep import run_sweep

EVALUATION_STEPS = (10e-3, 5e-3, 2.5e-3)  # m: 51, 101, 201 positions; 501 is the command's own sweep
TRAINING_POSITIONS = (3, 5, 9, 15)


def end_to_end() -> dict[str, float]:
    """Run the command once; print its phases, wall time and peak memory; return its ``timings_s``."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cs1"
        argv = [sys.executable, "-m", "gpff.cli", "cs1", "--out", str(out)]
        started = time.perf_counter()
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wall = time.perf_counter() - started
        rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024  # Linux reports KiB
        t = json.loads((out / "metrics.json").read_text(encoding="utf-8"))["timings_s"]
    n = int(t["evaluation_positions"])
    print(f"gpff cs1 --out DIR (defaults: {n} evaluation positions, {t['jobs']} job), a new process:")
    for label, value in (
        ("learning and design (ILC at the grid and MI positions, GPs, MI designs)", t["learning_and_design"]),
        (f"evaluation sweep ({n} positions)", t["evaluation_sweep"]),
        ("report (figures, HTML)", t["report"]),
        ("the command, in process (study, report, writing)", t["command_total"]),
        ("process wall time (interpreter start-up and imports included)", wall),
    ):
        print(f"  {label:<72} {value:6.1f} s")
    print(f"  {'peak memory of the process (max RSS)':<72} {rss / 2**20:6.0f} MiB")
    print("  baseline: none (no other implementation of the study exists to run)")
    return t


def evaluation_scaling(command: dict[str, float]) -> None:
    config = CS1Config()
    sizes, times = [], []
    print("cost vs evaluation positions (the evaluation sweep, 1 job, in this process):")
    print(f"  {'positions':>9}  {'time [s]':>8}  {'per position [ms]':>17}")
    for step in EVALUATION_STEPS:
        positions = replace(config, evaluation_step=step).evaluation_positions
        started = time.perf_counter()
        run_sweep(config, positions)
        elapsed = time.perf_counter() - started
        sizes.append(positions.size)
        times.append(elapsed)
        print(f"  {positions.size:>9}  {elapsed:>8.2f}  {1e3 * elapsed / positions.size:>17.2f}")
    n, elapsed = int(command["evaluation_positions"]), float(command["evaluation_sweep"])
    sizes.append(n)
    times.append(elapsed)
    print(f"  {n:>9}  {elapsed:>8.2f}  {1e3 * elapsed / n:>17.2f}   (the command's sweep above, another process)")
    print(f"  fitted exponent: time ∝ positions^{fitted_exponent(sizes, times):.2f}")


def training_scaling() -> None:
    sizes, times = [], []
    print("cost vs training positions (run_cs1, grid and MI designs of n positions, 51 evaluation positions):")
    print(f"  {'n':>3}  {'learning and design [s]':>23}  {'evaluation [s]':>14}  {'study [s]':>9}")
    for n in TRAINING_POSITIONS:
        grid = tuple(float(p) for p in np.round(np.linspace(-0.24, 0.0, n), 3))
        config = replace(CS1Config(), grid=grid, n_positions=n).quick()
        t = run_cs1(config).metrics["timings_s"]
        sizes.append(n)
        times.append(t["learning_and_design"])
        total = t["learning_and_design"] + t["evaluation_sweep"]
        print(f"  {n:>3}  {t['learning_and_design']:>23.2f}  {t['evaluation_sweep']:>14.2f}  {total:>9.2f}")
    print(f"  fitted exponent: learning and design ∝ n^{fitted_exponent(sizes, times):.2f}")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(f"peak memory of this process (sections 2 and 3, max RSS): {rss / 2**20:.0f} MiB")


def main() -> None:
    evaluation_scaling(end_to_end())
    training_scaling()


if __name__ == "__main__":
    main()
