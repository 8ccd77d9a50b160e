"""``gpff study design``: the Monte-Carlo comparison of CS1's designs; writes metrics.json, report.html, figures/.

:func:`add_parser` imports nothing of the numerical stack (so that ``gpff --help`` starts at once);
:func:`run` validates the options (one line and exit status 2 for a bad one), runs
:func:`~gpff.cases.study.design.study.run_design_study` and renders the report.
"""

from __future__ import annotations

import argparse
import math
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from gpff.cases._shared import connect_scheduler, say, write_json
from gpff.cases.study.design.choices import DEFAULT_RUNS, MAX_JOBS, MAX_RUNS, QUICK_RUNS
from gpff.parallel import check_scheduler_address

__all__ = ["add_parser", "parse_options", "run"]

_MAX_SEED = 2**63 - 1


def add_parser(subparsers: Any) -> None:
    """Register ``design`` on the ``gpff study`` subparsers object."""
    p = subparsers.add_parser(
        "design",
        help="grid vs max-variance vs MI designs of CS1 (each with the symmetric and the plain kernel) over R runs",
        description="The statistical version of the article's Fig. 11 for case study 1: the equidistant grid, the "
        "maximum-variance and the mutual-information designs, each with the symmetric and the plain kernel, over R "
        "noise realisations and seeds; writes metrics.json, report.html and figures/ into DIR.",
        epilog="docs/design-study.md describes the study, how to read its report and the default run's numbers.",
    )
    p.add_argument(
        "--runs",
        metavar="R",
        default=None,
        help=f"Monte-Carlo runs, 1..{MAX_RUNS} (default {DEFAULT_RUNS}; {QUICK_RUNS} with --quick)",
    )
    p.add_argument(
        "--jobs",
        metavar="N",
        default=None,
        help=f"local worker processes, 1..{MAX_JOBS} (default 1; results do not depend on it)",
    )
    p.add_argument(
        "--scheduler", metavar="ADDRESS", default=None, help="run the sweeps on the Dask scheduler at ADDRESS instead"
    )
    p.add_argument(
        "--out", metavar="DIR", default="design-study-results", help="output folder (default ./design-study-results)"
    )
    p.add_argument("--seed", metavar="S", default="0", help="root seed of the runs, an integer >= 0 (default 0)")
    p.add_argument(
        "--noise-std",
        metavar="M",
        default=None,
        help="measurement noise during learning, m (default CS1's 1e-9)",
    )
    p.add_argument("--quick", action="store_true", help=f"{QUICK_RUNS} runs, evaluated every 10 mm (tests, previews)")
    p.set_defaults(func=run)


def _integer(text: str | None, option: str, low: int, high: int, default: int) -> int:
    if text is None:
        return default
    try:
        value = int(str(text).strip())
    except ValueError:
        raise ValueError(f"{option} must be an integer from {low} to {high}, got {text!r}") from None
    if not low <= value <= high:
        raise ValueError(f"{option} must be an integer from {low} to {high}, got {value}")
    return value


def parse_options(args: argparse.Namespace) -> dict[str, Any]:
    """The checked options: ``runs``, ``jobs``, ``scheduler``, ``seed``, ``noise_std`` (m or None), ``out`` (Path).

    Raises
    ------
    ValueError
        One line naming the option and what it accepts.
    """
    runs = _integer(args.runs, "--runs", 1, MAX_RUNS, QUICK_RUNS if args.quick else DEFAULT_RUNS)
    if args.jobs is not None and args.scheduler is not None:
        raise ValueError("give --jobs (local processes) or --scheduler (a Dask cluster), not both")
    jobs = _integer(args.jobs, "--jobs", 1, MAX_JOBS, 1)
    scheduler = None if args.scheduler is None else check_scheduler_address(args.scheduler)
    seed = _integer(args.seed, "--seed", 0, _MAX_SEED, 0)
    noise = None
    if args.noise_std is not None:
        try:
            noise = float(args.noise_std)
        except ValueError:
            noise = math.nan
        if not (math.isfinite(noise) and noise >= 0.0):
            raise ValueError(f"--noise-std must be a finite number of metres >= 0, got {args.noise_std!r}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file; give a folder for metrics.json, report.html and figures/")
    return {"runs": runs, "jobs": jobs, "scheduler": scheduler, "seed": seed, "noise_std": noise, "out": out}


def _bar(total: int, unit: str, desc: str, stack: ExitStack) -> Any:
    """A ``progress(done)`` callback drawing a bar from its first call on (terminal only)."""
    from gpff.progress import ProgressBar

    bar: list[ProgressBar] = []

    def progress(done: int) -> None:
        if not bar:
            bar.append(stack.enter_context(ProgressBar(total, unit=unit, desc=desc)))
        bar[0].update_to(done)

    return progress


def run(args: argparse.Namespace) -> int:
    """Run the design study with the parsed options; returns the exit status."""
    options = parse_options(args)
    from dataclasses import replace

    from gpff.cases.cs1.config import CS1Config
    from gpff.cases.study.design.config import DesignStudyConfig
    from gpff.cases.study.design.report import write_design_study_report
    from gpff.cases.study.design.study import run_design_study

    start = time.perf_counter()
    cs1 = CS1Config() if options["noise_std"] is None else CS1Config(noise_std=options["noise_std"])
    config = DesignStudyConfig(cs1=cs1, runs=options["runs"], seed=options["seed"])
    if args.quick:
        config = replace(config, cs1=cs1.quick())
    out: Path = options["out"]
    n = int(config.evaluation_positions.size)
    where = f"scheduler {options['scheduler']}" if options["scheduler"] else f"{options['jobs']} job(s)"
    say(f"gpff study design: {config.runs} runs of 6 variants, scored at {n} positions ({where})")
    connect_scheduler(options["scheduler"])  # now, not after the first runs
    with ExitStack() as bars:
        result = run_design_study(
            config,
            jobs=options["jobs"],
            scheduler=options["scheduler"],
            progress=_bar(config.runs, "run", "runs", bars),
            sweep_progress=_bar(n, "position", "evaluation sweep", bars),
        )
    write_json(result.metrics, out / "metrics.json")
    say("gpff study design: rendering the report")
    rendering = time.perf_counter()
    page = write_design_study_report(result.metrics, out)
    result.metrics["timings_s"]["report"] = time.perf_counter() - rendering
    result.metrics["timings_s"]["command_total"] = time.perf_counter() - start
    write_json(result.metrics, out / "metrics.json")
    print(f"gpff study design: wrote {out / 'metrics.json'}, {page} and {out / 'figures'}/")
    for v in result.metrics["variants"]:
        s = result.metrics["variant"][v]
        w, e = s["worst_case_error_m"]["summary"], s["end_error_m"]["summary"]
        print(
            f"  {result.metrics['labels'][v]:<34} worst case median {w['median'] * 1e6:.4f} um "
            f"[{w['q1'] * 1e6:.4f}, {w['q3'] * 1e6:.4f}], ends median {e['median'] * 1e6:.4f} um"
        )
    print(f"  {result.metrics['winner']['worst_case_error_m']['statement']}")
    for kind, verdict in result.metrics["winner_by_kernel"].items():
        print(f"  among the {kind}-kernel designs: {verdict['worst_case_error_m']['statement']}")
    print(f"  study {result.metrics['runtime_s']:.1f} s, total {time.perf_counter() - start:.1f} s")
    return 0
