"""``gpff campaign …`` subcommands: init, run, next, ingest, status, append, unappend, report, check, feedforward, export.

Every failure caused by the user's input (configuration, files, store) ends
with a one-line message on stderr and exit status 2, and leaves the store
unchanged.

Building the parser imports nothing of the numerical stack (NumPy, SciPy,
scikit-learn, python-control, matplotlib, pydantic): each command imports the
campaign engine when it runs, so ``gpff --help`` starts at once and a script
calling ``next``/``ingest`` between trials pays only for what the command needs.
"""

from __future__ import annotations

import argparse
import functools
import json
import sqlite3
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gpff.progress import ProgressBar

__all__ = ["USER_ERRORS", "CommandError", "add_campaign_parser"]


def _trial_progress(bar: ProgressBar, positions: int, trials: int) -> Callable[[Any, Any], None]:
    """The engine's ``progress(plan, record)`` callback: one step of ``bar`` per trial, with where and how well."""

    def progress(plan: Any, rec: Any) -> None:
        where = ", ".join(f"{x * 1e3:.1f}" for x in plan.position)
        bar.note(
            f"position {plan.step + 1}/{positions} ({where} mm) trial {rec.trial + 1}: |e|2 = {rec.error_2norm:.3e} m"
        )
        bar.update_to(plan.step * trials + rec.trial + 1)

    return progress


class CommandError(ValueError):
    """A campaign command failed on bad input; the message is one line."""


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return f"campaign store: {text}" if isinstance(exc, sqlite3.Error) else text


def _guarded(command: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """Turn every user error raised deep inside ``command`` into a one-line :class:`CommandError`."""

    @functools.wraps(command)
    def run(args: argparse.Namespace) -> int:
        try:
            status = command(args)
            sys.stdout.flush()  # a reader that left (`| head`) shows up here, for gpff.cli.main to handle
            return status
        except BrokenPipeError:  # an OSError, but no user error: the reader of stdout left
            raise
        except USER_ERRORS as exc:
            raise CommandError(_one_line(exc)) from None

    return run


def _open(directory: str, readonly: bool = False) -> Any:
    """The campaign in ``directory``; ``readonly`` for commands that only read (the store is never written)."""
    from gpff.campaign.engine import Campaign

    return Campaign.open(directory, readonly=readonly)


def _cmd_init(args: argparse.Namespace) -> int:
    from gpff.campaign.engine import Campaign

    with Campaign.init(args.directory, args.config) as c:
        print(
            f"created campaign in {c.directory} ({c.config.machine.kind} machine, "
            f"{c.config.design.strategy} design, {c.config.stop.n_positions} positions)"
        )
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    with _open(args.directory) as c:
        if c.config.machine.kind == "file-exchange":
            raise CommandError("this campaign's machine is real (file exchange); use 'gpff campaign next' and 'ingest'")
        positions, trials = c.config.stop.n_positions, c.config.ilc.trials
        with ProgressBar(positions * trials, unit="trial", desc="campaign") as bar:
            c.run(c.machine(), progress=_trial_progress(bar, positions, trials))
        status = c.status()
        print(f"campaign finished: {len(status['positions_done'])} positions, {status['trials']} trials")
    return 0


def _cmd_next(args: argparse.Namespace) -> int:
    with _open(args.directory) as c:
        path = c.next_request()
        if path is None:
            print("campaign finished: no more trials to request")
        else:
            print(path)
        sys.stdout.flush()
        _keep_status(c)
    return 0


def _warning_lines(call: Callable[[], Any]) -> Any:
    """Run ``call``; campaign warnings it issues become 'gpff: warning: …' lines on stderr."""
    from gpff.campaign.engine import CampaignWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CampaignWarning)
        result = call()
    for w in caught:
        if issubclass(w.category, CampaignWarning):
            print(f"gpff: warning: {w.message}", file=sys.stderr)
        else:  # issued again, for the command line (gpff.cli) to put in words
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return result


def _cmd_ingest(args: argparse.Namespace) -> int:
    max_error = _metres(args.max_error, "--max-error")
    with _open(args.directory) as c:
        rec = _warning_lines(lambda: c.ingest(args.file, max_error=max_error))
        print(
            f"ingested trial {rec.trial + 1} at position {_mm(rec.position)}: "
            f"error 2-norm {rec.error_2norm:.4e} m; θ = {rec.theta_after.tolist()}"
        )
        if c.finished():
            print("campaign finished")
        sys.stdout.flush()
        _keep_status(c)
    return 0


def _cmd_status(args: argparse.Namespace) -> int:
    with _open(args.directory, readonly=True) as c:
        status = c.status()
    if args.json:
        print(json.dumps(status, indent=2))
        return 0
    print(f"positions done ({len(status['positions_done'])}): " + ", ".join(_mm(p) for p in status["positions_done"]))
    print(f"trials: {status['trials']}")
    nxt = status["next_position"]
    print(f"next position: {_mm(nxt) if nxt is not None else 'none (finished or waiting for a measurement)'}")
    reason = status.get("stop_reason")
    print(f"finished: {status['finished']}" + (f" (stop rule: {reason})" if status["finished"] and reason else ""))
    print(f"hyperparameters: {json.dumps(status['hyperparameters'])}")
    for par in (status.get("extrapolation") or {}).get("parameters", []):
        if par["flagged"]:
            runs = par["intervals"] or []  # 1-D: runs of candidates [first, last] m; None for d > 1
            where = "; ".join(f"{_mm([lo])} .. {_mm([hi])}" for lo, hi in runs) or f"{par['flagged']} candidates"
            print(
                f"extrapolated: {par['name']}: posterior std above {status['extrapolation']['ratio']:g} x the data's "
                f"spread at {where} (worst {par['worst']['ratio']:.2g} x at {_mm(par['worst']['position'])}); "
                "feedforward there is extrapolated: learn there or widen the design"
            )
    if status["pending_requests"]:
        print(f"pending requests: {', '.join(status['pending_requests'])}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from gpff.campaign.report import write_campaign_report

    with _open(args.directory, readonly=True) as c:
        path = write_campaign_report(c, Path(args.out) if args.out else None)
    print(path)
    return 0


def _mm(position: Any) -> str:
    """A position (m, any sequence) for people: mm, without the binary round-off digits."""
    return "[" + ", ".join(f"{float(x) * 1e3:.6g}" for x in position) + "] mm"


def _cmd_append(args: argparse.Namespace) -> int:
    with _open(args.directory) as c:
        added = c.append_file(args.file, allow_repeats=args.allow_repeats)
        n = c.store.gp_data_count()
        print(f"appended {added} estimate(s) from {args.file}; the GPs now have {n} data")
        sys.stdout.flush()
        if not args.no_refit:
            _keep_status(c)
    return 0


def _keep_status(campaign: Any) -> None:
    """After a command that recorded something: refit the GPs and keep the status, so that ``status`` is answered
    from the store (a new process then imports no GP code for it).

    The estimates are committed already: a status that cannot be computed now is reported on stderr
    (the next ``status`` says why in full) and is no failure of the command.
    """
    try:
        with warnings.catch_warnings():  # the fit's warnings are the status's to report
            warnings.simplefilter("ignore")
            campaign.status()
    except (ValueError, OSError, sqlite3.Error, ArithmeticError, RuntimeError) as exc:  # USER_ERRORS, a failed fit
        print(
            f"note: the status was not computed ({_one_line(exc)}); 'gpff campaign status' computes it",
            file=sys.stderr,
        )


def _row_range(text: str | None) -> tuple[int, int] | None:
    """``--rows FIRST-LAST`` (or one row ``N``), 1-based and inclusive, as a pair; None if not given."""
    if text is None:
        return None
    first, sep, last = text.strip().partition("-")
    if not (first.isascii() and first.isdigit() and (not sep or (last.isascii() and last.isdigit()))):
        raise CommandError(f"--rows must be FIRST-LAST or N (1-based row numbers of the file), got {text!r}")
    pair = (int(first), int(last) if sep else int(first))
    if not 1 <= pair[0] <= pair[1]:
        raise CommandError(f"--rows {text}: need 1 <= FIRST <= LAST")
    return pair


def _cmd_unappend(args: argparse.Namespace) -> int:
    rows = _row_range(args.rows)
    with _open(args.directory) as c:
        n = c.unappend_file(args.file, reason=args.reason or "", rows=rows)
        left = c.store.gp_data_count()
        which = "" if rows is None else f" (rows {rows[0]}-{rows[1]})"
        print(
            f"took back {n} estimate(s){which} appended from {args.file} (recorded in the store's history); "
            f"the GPs now have {left} data"
        )
        sys.stdout.flush()
        if not args.no_refit:
            _keep_status(c)
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from gpff.campaign.check import check_campaign

    with _open(args.directory, readonly=True) as c:
        report = check_campaign(c)
    if report.healthy:
        counts = ", ".join(f"{n} {t}" for t, n in sorted(report.rows.items()))
        print(f"{report.path}: healthy ({counts})")
        return 0
    for line in report.problems:
        print(f"damaged: {line}")
    raise CommandError(
        f"{report.path} is damaged: {len(report.problems)} problem(s), listed above; restore the store from a backup"
    )


def _cmd_feedforward(args: argparse.Namespace) -> int:
    from gpff.campaign.deploy import write_feedforward

    with _open(args.directory, readonly=True) as c:
        path, evaluation = write_feedforward(c, args.reference, args.position, args.out, args.at, args.along)
    print(f"wrote the feedforward ({evaluation}) to {path}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from gpff.campaign.deploy import export_campaign

    with _open(args.directory, readonly=True) as c:
        paths = export_campaign(c, args.format, args.out, args.prefix)
    print("\n".join(str(p) for p in paths))
    return 0


def _metres(text: str | None, option: str) -> float | None:
    """A positive, finite length in m given as ``option`` (None if not given)."""
    if text is None:
        return None
    from gpff.validation import positive_scalar

    try:
        return positive_scalar(float(text), option)
    except (TypeError, ValueError):
        raise CommandError(f"{option} must be a positive, finite number of metres, got {text!r}") from None


def add_campaign_parser(sub: Any) -> None:
    """Register ``gpff campaign`` and its subcommands on a subparsers object."""
    camp = sub.add_parser("campaign", help="persistent learning campaigns on simulated or real machines")
    cs = camp.add_subparsers(dest="campaign_command", metavar="SUBCOMMAND", required=True)
    p = cs.add_parser("init", help="validate a TOML configuration and create the campaign store")
    p.add_argument("directory")
    p.add_argument("--config", required=True, help="campaign configuration (TOML)")
    p.set_defaults(func=_guarded(_cmd_init))
    p = cs.add_parser("run", help="drive the simulated machine until the stopping rule holds (resumes)")
    p.add_argument("directory")
    p.set_defaults(func=_guarded(_cmd_run))
    p = cs.add_parser("next", help="write the next trial request for a real machine and print its path")
    p.add_argument("directory")
    p.set_defaults(func=_guarded(_cmd_next))
    p = cs.add_parser("ingest", help="take a measured trial file")
    p.add_argument("directory")
    p.add_argument("file")
    p.add_argument(
        "--max-error",
        metavar="X",
        help="bound on the peak |error| (m) for this file only, instead of machine.max_error",
    )
    p.set_defaults(func=_guarded(_cmd_ingest))
    p = cs.add_parser("status", help="positions done, trials, hyperparameters, next position")
    p.add_argument("directory")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_guarded(_cmd_status))
    p = cs.add_parser("append", help="continuous learning: append estimates gathered during normal operation")
    p.add_argument("directory")
    p.add_argument(
        "file",
        help=".npz (arrays 'positions' (n, d) m, 'estimates' (n, nθ)) or .csv (d + nθ columns); "
        "each file is appended once",
    )
    p.add_argument(
        "--allow-repeats",
        action="store_true",
        help="accept rows equal, bit for bit, to estimates already stored (refused by default)",
    )
    p.add_argument(
        "--no-refit",
        action="store_true",
        help="record only: leave the refit of the GPs (and the status) to the next command that needs them, "
        "for a host that records often and looks at the status seldom",
    )
    p.set_defaults(func=_guarded(_cmd_append))
    p = cs.add_parser(
        "unappend", help="take back the estimates of an appended file (kept in the store's history, no GP data)"
    )
    p.add_argument("directory")
    p.add_argument(
        "--file",
        required=True,
        metavar="SHA256_OR_PATH",
        help="the appended file: its SHA-256 (or 8+ first hex digits) or its path",
    )
    p.add_argument(
        "--rows", metavar="FIRST-LAST", help="only these estimate rows of the file (1-based, inclusive; default all)"
    )
    p.add_argument("--reason", help="why, recorded with the withdrawal")
    p.add_argument(
        "--no-refit",
        action="store_true",
        help="record only: leave the refit of the GPs (and the status) to the next command that needs them, "
        "for a host that records often and looks at the status seldom",
    )
    p.set_defaults(func=_guarded(_cmd_unappend))
    p = cs.add_parser("check", help="check the store: SQLite integrity, schema, every stored row (read only)")
    p.add_argument("directory")
    p.set_defaults(func=_guarded(_cmd_check))
    p = cs.add_parser("feedforward", help="the learned feedforward of a new motion task (reference file in, f out)")
    p.add_argument("directory")
    p.add_argument("--reference", required=True, help="reference file (.npz/.mat/.csv: ts, reference, reference_unit)")
    p.add_argument("--position", required=True, metavar="P", help="position the reference is relative to, m (x,y,…)")
    p.add_argument("--out", required=True, help="result file (.npz/.mat/.csv); must not exist")
    p.add_argument("--at", choices=("start", "middle", "end"), default="start", help="where θ is frozen")
    p.add_argument("--along", action="store_true", help="evaluate θ(p(t)) sample by sample along the move instead")
    p.set_defaults(func=_guarded(_cmd_feedforward))
    p = cs.add_parser("export", help="export the learned feedforward for a real-time target (JSON or C99)")
    p.add_argument("directory")
    p.add_argument("--format", required=True, choices=("json", "c"))
    p.add_argument("--out", required=True, help="JSON: the file; C: PATH, written as PATH.h and PATH.c")
    p.add_argument("--prefix", default="gpff", help="C: prefix of the public names (default gpff)")
    p.set_defaults(func=_guarded(_cmd_export))
    p = cs.add_parser("report", help="write an HTML report of the campaign so far")
    p.add_argument("directory")
    p.add_argument("--out", help="output folder (default DIR/report)")
    p.set_defaults(func=_guarded(_cmd_report))


#: Exceptions that mean "bad input" (configuration, signal files, store, file system): reported in
#: one line with exit status 2. ValueError covers ConfigError, StoreError, CampaignError,
#: SignalFileError, CorruptBlobError and tomllib.TOMLDecodeError; OSError missing or unreadable
#: files and directories; sqlite3.Error a damaged or locked store.
USER_ERRORS: tuple[type[BaseException], ...] = (ValueError, OSError, sqlite3.Error)
