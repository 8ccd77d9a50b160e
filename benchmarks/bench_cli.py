"""Start-up benchmark of the ``gpff`` command line: process wall time, median of 5 runs.

Run:  .venv/bin/python benchmarks/bench_cli.py   (from a source tree: PYTHONPATH=src)

Each command runs as a new process (``python -m gpff.cli …``, what the ``gpff``
console script runs), so the time includes the interpreter's start-up and every
import; ``python -c pass``, measured in the same run, is the floor. The campaign
for ``status --json`` is made here, in a temporary folder, from
examples/beam-campaign.toml with 2 positions of 2 trials on a 25 mm grid (not timed).

Targets: ``gpff --version`` and ``gpff --help`` ≤ 0.3 s; ``gpff campaign status DIR
--json`` ≤ 1 s (it opens the store through the campaign engine).
"""

from __future__ import annotations

import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPEATS = 5
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "beam-campaign.toml"
GPFF = [sys.executable, "-m", "gpff.cli"]


def wall_time(argv: list[str], repeats: int = REPEATS) -> float:
    """Median wall time of ``repeats`` runs of the process ``argv`` (each must exit 0), s."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def small_campaign(folder: Path) -> Path:
    """A finished campaign from the example: 2 positions, 2 trials, a 25 mm candidate grid."""
    text = EXAMPLE.read_text(encoding="utf-8")
    for pattern, value in (
        (r"(?m)^n_positions = \d+", "n_positions = 2"),
        (r"(?m)^trials = \d+", "trials = 2"),
        (r"(?m)^data_trials = \[\d+, \d+\]", "data_trials = [2, 2]"),
        (r"(?m)^step = \[[^\]]*\]", "step = [0.025]"),
        (r"(?m)^initial = \[\[[^\]]*\]\]", "initial = [[-0.25]]"),
    ):
        text, n = re.subn(pattern, value, text, count=1)
        if n != 1:
            raise SystemExit(f"{EXAMPLE} has no line matching {pattern!r}; update this benchmark")
    config = folder / "campaign.toml"
    config.write_text(text, encoding="utf-8")
    directory = folder / "campaign"
    subprocess.run(
        [*GPFF, "campaign", "init", str(directory), "--config", str(config)], check=True, stdout=subprocess.DEVNULL
    )
    subprocess.run([*GPFF, "campaign", "run", str(directory)], check=True, stdout=subprocess.DEVNULL)
    return directory


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        directory = small_campaign(Path(tmp))
        cases = [
            ("python -c pass (floor)", [sys.executable, "-c", "pass"], None),
            ("gpff --version", [*GPFF, "--version"], 0.3),
            ("gpff --help", [*GPFF, "--help"], 0.3),
            ("gpff cs1 --help", [*GPFF, "cs1", "--help"], None),
            ("gpff campaign --help", [*GPFF, "campaign", "--help"], None),
            ("gpff campaign status DIR --json", [*GPFF, "campaign", "status", str(directory), "--json"], 1.0),
        ]
        print(f"process wall time, median of {REPEATS} runs ({sys.executable})")
        print(f"  {'command':<34} {'time [s]':>9}  {'target':>8}")
        for label, argv, target in cases:
            t = wall_time(argv)
            verdict = "" if target is None else f"≤ {target:g} s {'met' if t <= target else 'MISSED'}"
            print(f"  {label:<34} {t:>9.3f}  {verdict}")
    rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024  # Linux reports KiB
    print(
        f"peak memory of the largest process started (max RSS, the campaign's set-up included): {rss / 2**20:.0f} MiB"
    )


if __name__ == "__main__":
    main()
