"""``gpff cs1``: run case study 1 and write metrics.json, report.html and figures/.

The command composes the computation (:mod:`gpff.cases.cs1.study`, which also
judges the claims) and the rendering (:mod:`gpff.cases.cs1.report`, from the
metrics alone). :func:`add_parser` imports nothing of the numerical stack (so
that ``gpff --help`` starts at once); :func:`run` imports it.
"""

from __future__ import annotations

import argparse
import sys
import time
from contextlib import ExitStack
from dataclasses import replace
from pathlib import Path
from typing import Any

from gpff.cases._shared import connect_scheduler, scheduler_address, write_json
from gpff.cases._shared import positive_int as _positive_int
from gpff.cases._shared import say as _say
from gpff.cases.cs1.choices import KERNELS, QUICK_EVALUATION_STEP

__all__ = ["add_parser", "run", "write_json"]


def _non_negative_float(text: str) -> float:
    from gpff.validation import positive_scalar

    try:
        return positive_scalar(float(text), "the value", allow_zero=True)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a finite number of seconds >= 0, got {text!r} ({exc})") from None


def add_parser(subparsers: Any) -> None:
    """Register ``cs1`` on an ``argparse`` subparsers object (``parser.add_subparsers()``)."""
    p = subparsers.add_parser(
        "cs1",
        help="case study 1: flexible beam, GP snap feedforward, grid vs MI design (article §IV)",
        description="Run the article's first case study (Poot et al., IEEE TCST 2024, §IV: a flexible beam) and write metrics.json, "
        "report.html and figures/ into DIR.",
        epilog="docs/cs1.md describes the configuration, what the report shows and where the results differ from the article.",
    )
    p.add_argument("--out", metavar="DIR", default="cs1-results", help="output folder (default ./cs1-results)")
    p.add_argument("--seed", type=int, default=0, help="seed of the measurement noise (default 0)")
    p.add_argument(
        "--jobs",
        type=_positive_int,
        default=1,
        metavar="N",
        help="worker processes for the evaluation sweep (default 1; results do not depend on it)",
    )
    p.add_argument(
        "--scheduler",
        type=scheduler_address,
        default=None,
        metavar="ADDRESS",
        help="run the evaluation sweep on the Dask cluster whose scheduler is at ADDRESS (tcp://host:port, "
        'as `dask scheduler` prints; needs the dask extra, pip install "gpff[dask]"); excludes --jobs > 1; '
        "results do not depend on it",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help=f"evaluate every {QUICK_EVALUATION_STEP * 1e3:g} mm instead of every mm (tests, previews)",
    )
    p.add_argument(
        "--kernel",
        choices=KERNELS,
        default="reflective",
        help="snap-parameter kernel: eq. (35) 'reflective' (default), 'normalized' or 'folded'",
    )
    p.add_argument(
        "--half-sample-shift",
        action="store_true",
        help="evaluate the basis at t_k + ts/2 (removes the zero-order-hold lag; not the article's basis)",
    )
    p.add_argument(
        "--settle-time",
        type=_non_negative_float,
        default=0.0,
        metavar="S",
        help="seconds at rest after the motion that belong to each trial, learned and scored "
        "(default 0: the trial is the motion, as in the article)",
    )
    p.set_defaults(func=run)


def _evaluation_bar(total: int, stack: ExitStack) -> Any:
    """A ``progress(done)`` callback that draws the evaluation sweep's bar from its first call on (terminal only)."""
    from gpff.progress import ProgressBar

    bar: list[ProgressBar] = []

    def progress(done: int) -> None:
        if not bar:  # not before: learning and design come first, and take a while of their own
            bar.append(stack.enter_context(ProgressBar(total, unit="position", desc="evaluation")))
        bar[0].update_to(done)

    return progress


def run(args: argparse.Namespace) -> int:
    """Run CS1 with the parsed options; returns the exit status."""
    from gpff.cases.cs1.config import CS1Config
    from gpff.cases.cs1.report import write_cs1_report
    from gpff.cases.cs1.study import run_cs1

    start = time.perf_counter()
    config = CS1Config(seed=args.seed, kernel=args.kernel, settle_time=args.settle_time)
    if args.half_sample_shift:
        config = replace(config, basis_time_shift=0.5 * config.ts)
    if args.quick:
        config = config.quick()
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file; give a folder for metrics.json, report.html and figures/")
    if args.scheduler is not None and args.jobs > 1:
        raise ValueError(
            f"--scheduler {args.scheduler} runs the evaluation sweep on the Dask cluster and --jobs {args.jobs} "
            "in local processes: give one of them"
        )
    connect_scheduler(args.scheduler)  # now, not after the learning
    n = int(config.evaluation_positions.size)
    where = f"on the Dask cluster at {args.scheduler}" if args.scheduler else f"{args.jobs} job(s)"
    _say(f"gpff cs1: learning, design and evaluation at {n} positions ({where})")
    with ExitStack() as bars:
        result = run_cs1(
            config,
            jobs=args.jobs,
            progress=_evaluation_bar(n, bars),
            campaign_dir=out / "campaigns",
            scheduler=args.scheduler,
        )
    write_json(result.metrics, out / "metrics.json")
    _say("gpff cs1: rendering the report")
    rendering = time.perf_counter()
    page = write_cs1_report(result.metrics, out)
    # the report shows the study's runtime; metrics.json also gets the command's wall time
    result.metrics["timings_s"]["report"] = time.perf_counter() - rendering
    result.metrics["timings_s"]["command_total"] = time.perf_counter() - start
    write_json(result.metrics, out / "metrics.json")
    c = result.metrics["claims"]
    f = c["factor_vs_snap_ff"]
    print(f"gpff cs1: wrote {out / 'metrics.json'}, {page} and {out / 'figures'}/")
    print(
        f"  ILC at 0 mm: error 2-norm reduced {c['ilc_center_reduction']:.1f}x (converged at trial "
        f"{c['ilc_center_converged_trial']})"
    )
    print(
        "  factor vs snap ff at -250/+250 mm: "
        + ", ".join(
            f"{k} {f[k]['at_minus_end']:.2f}/{f[k]['at_plus_end']:.2f}"
            for k in ("gp_mi", "gp_grid", "local_ilcbf", "optimum")
        )
    )
    print(
        "  GP / local ILCBF error ratio: "
        + ", ".join(f"{k} {v['min']:.3f}..{v['max']:.3f}" for k, v in c["gp_vs_local"].items())
    )
    g = c["datadriven_gap_closed"]
    print(
        f"  data-driven ILC: GP ff closes {100 * g['at_minus_end']:.1f}/{100 * g['at_plus_end']:.1f} % of the gap "
        f"local ILCBF -> optimum at -250/+250 mm (factor vs snap ff "
        f"{f['gp_mi_datadriven']['at_minus_end']:.2f}/{f['gp_mi_datadriven']['at_plus_end']:.2f})"
    )
    print(
        "  MI picks: "
        + "; ".join(f"{k} [{', '.join(f'{p * 1e3:g}' for p in v)}] mm" for k, v in c["mi_picks_m"].items())
    )
    print(f"  study {result.metrics['runtime_s']:.1f} s, total {time.perf_counter() - start:.1f} s", file=sys.stdout)
    return 0
