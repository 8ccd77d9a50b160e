"""``gpff cs2``: run case study 2 and write metrics.json, report.html and figures/.

The command composes the computation (:mod:`gpff.cases.cs2.study`, which also judges the claims)
and the rendering (:mod:`gpff.cases.cs2.report`, from the metrics alone). :func:`add_parser`
imports nothing of the numerical stack; :func:`run` imports it. Bad settings raise ValueError
before anything is written (the ``gpff`` command line turns that into exit status 2).
"""

from __future__ import annotations

import argparse
import sys
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from gpff.cases._shared import connect_scheduler, positive_int, say, scheduler_address, write_json
from gpff.cases.cs2.choices import DESIGNS, QUICK

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> None:
    """Register ``cs2`` on an ``argparse`` subparsers object (``parser.add_subparsers()``)."""
    p = subparsers.add_parser(
        "cs2",
        help="case study 2: wirebonder twin with force ripple, 2-D sequential MI, calibration (article §V)",
        description="Run the article's second case study (Poot et al., IEEE TCST 2024, §V: a wirebonder with motor "
        "force ripple) on its digital twin and write metrics.json, report.html and figures/ into DIR.",
        epilog="docs/cs2.md describes the twin, the configuration, what the report shows and the results.",
    )
    p.add_argument("--out", metavar="DIR", default="cs2-results", help="output folder (default ./cs2-results)")
    p.add_argument("--seed", type=int, default=0, help="seed of the noise and disturbances (default 0)")
    p.add_argument(
        "--jobs",
        type=positive_int,
        default=1,
        metavar="N",
        help="worker processes for the two designs' learning and the test positions (default 1; results do not "
        "depend on it)",
    )
    p.add_argument(
        "--scheduler",
        type=scheduler_address,
        default=None,
        metavar="ADDRESS",
        help="run the evaluation at the test positions on the Dask cluster whose scheduler is at ADDRESS "
        '(tcp://host:port, as `dask scheduler` prints; needs the dask extra, pip install "gpff[dask]"); the two '
        "designs' learning writes its stores into --out and stays here, in --jobs processes; results do not "
        "depend on it",
    )
    p.add_argument(
        "--design",
        choices=DESIGNS,
        default=None,
        help="the design reported as GP feedforward (default: joint, the better one, docs/cs2.md)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="a reduced study for tests and previews: " + ", ".join(f"{k} = {v}" for k, v in QUICK.items()),
    )
    p.set_defaults(func=run)


_UNITS = {"learning": "position", "evaluation": "test position", "validation": "step"}


def _bars(stack: ExitStack) -> Any:
    """A ``progress(phase, done, total)`` callback drawing one bar per phase (terminal only, gpff.progress)."""
    from gpff.progress import ProgressBar

    bars: dict[str, ProgressBar] = {}

    def progress(phase: str, done: int, total: int) -> None:
        if phase not in bars:
            for bar in bars.values():
                bar.close()
            bars[phase] = stack.enter_context(ProgressBar(total, unit=_UNITS.get(phase, "step"), desc=phase))
        bars[phase].update_to(done)

    return progress


def run(args: argparse.Namespace) -> int:
    """Run CS2 with the parsed options; returns the exit status."""
    from dataclasses import replace

    from gpff.cases.cs2.config import CS2Config
    from gpff.cases.cs2.report import write_cs2_report
    from gpff.cases.cs2.study import run_cs2

    start = time.perf_counter()
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file; give a folder for metrics.json, report.html and figures/")
    config = CS2Config(seed=args.seed)
    if args.design is not None:
        config = replace(config, default_design=args.design)
    if args.quick:
        config = config.quick()
    connect_scheduler(args.scheduler)  # now, not after the learning
    where = f"{args.jobs} job(s)" + (f", evaluation on the Dask cluster at {args.scheduler}" if args.scheduler else "")
    say(f"gpff cs2: {config.n_positions} positions per design, {config.n_trials} trials each ({where})")
    with ExitStack() as bars:
        result = run_cs2(
            config, jobs=args.jobs, progress=_bars(bars), campaign_dir=out / "campaigns", scheduler=args.scheduler
        )
    say("gpff cs2: rendering the report")
    rendering = time.perf_counter()
    page = write_cs2_report(result.metrics, out)
    result.metrics["timings_s"]["report"] = time.perf_counter() - rendering
    result.metrics["timings_s"]["command_total"] = time.perf_counter() - start
    write_json(result.metrics, out / "metrics.json")
    c = result.metrics["claims"]
    v = c["verdicts"]
    g = c["gp_vs_local_measured"]
    print(f"gpff cs2: wrote {out / 'metrics.json'}, {page} and {out / 'figures'}/")
    print(
        f"  ILC at the centre: converged from trial {c['ilc_center_converged_trial']}, reduction {c['ilc_center_reduction']:.1f}x"
    )
    print(
        f"  GP / local ILCBF (measured): {g['min']:.3f}..{g['max']:.3f}; x-acceleration GP vs calibrated K_x: "
        f"correlation {_number(c['gp_x_correlation_with_calibration'])}"
    )
    dc = c["design_comparison"]
    print(
        "  design scores: " + ", ".join(f"{k} {s:.3f}" for k, s in dc["score"].items()) + f" (default {dc['default']})"
    )
    print("  claims: " + ", ".join(f"{k} {'yes' if x else ('no case' if x is None else 'NO')}" for k, x in v.items()))
    print(f"  study {result.metrics['runtime_s']:.1f} s, total {time.perf_counter() - start:.1f} s", file=sys.stdout)
    return 0


def _number(value: float | None) -> str:
    return "none (a flat GP)" if value is None else f"{value:.4f}"
