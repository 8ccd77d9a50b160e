"""Run every benchmark and write the results page: ``python -m benchmarks``.

Run from the repository root (from a source tree, ``PYTHONPATH=src`` is added for the benchmarks)::

    python -m benchmarks                       # all benchmarks -> docs/performance.md
    python -m benchmarks --only cli,trajectory # a subset (names: see --list)
    python -m benchmarks --quick               # reduced sizes where a benchmark supports it
    python -m benchmarks --out /tmp/perf.md    # write the page elsewhere

Each ``benchmarks/bench_NAME.py`` runs as its own process (``python benchmarks/bench_NAME.py``), so
its wall time and peak memory (the maximum resident set size of that process and of the processes it
waited for, from ``wait4``) belong to that benchmark alone. Its standard output is copied into the
page verbatim, except that the absolute paths of this checkout and of the interpreter are written as
``<repo>`` and ``<python>``. A benchmark that exits non-zero, or runs longer than ``--timeout``, is
reported in the page with the end of its standard error; the command then exits with status 1, after
the page is written.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import re
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent

#: Benchmarks in the order they run (cheap first), with what each measures.
BENCHMARKS: dict[str, str] = {
    "trajectory": "trajectory planning and sampling; Profile.evaluate vs scipy.interpolate.PPoly",
    "cli": "start-up of the gpff command line (process wall time)",
    "gp": "ParameterModel fit vs scikit-learn's GaussianProcessRegressor on the same data",
    "export": "evaluation of an exported θ(p): compiled C for one position, Python for 10⁶ positions",
    "loop": "closed-loop simulation (ClosedLoop.simulate, SG) vs control.forced_response",
    "ilc": "ILCBF trial update, SĜΨ by filtering vs the dense lifted N×N matrices of S and SG",
    "design": "greedy MI design vs the literal eq. (25)-(27); dense and Kronecker-grid paths",
    "cs1": "gpff cs1 end to end, by phase; cost vs evaluation and training positions",
    "cs2": "gpff cs2 end to end, by phase; one twin trial vs the frozen linear loop; cost vs positions",
    "continuous": "continuous learning: a campaign of 10⁶ estimates, append, refit and status",
}

#: Wall-time budget of each benchmark on the reference machine (2 cores, shared), s: together the command's
#: 10 minutes (:data:`TOTAL_TARGET_S`). Shown next to the measured wall time; exceeding it is not a failure.
BUDGET_S: dict[str, float] = {
    "trajectory": 10,
    "cli": 25,
    "gp": 25,
    "export": 25,
    "loop": 40,
    "ilc": 30,
    "design": 70,
    "cs1": 110,
    "cs2": 140,
    "continuous": 125,
}

#: Benchmarks that accept ``--quick`` (a reduced problem size; see their docstrings).
QUICK = {"design"}

#: A stated target and its verdict in a benchmark's output: ``[met] WHAT: MEASURED`` (``benchmarks/_common.py``),
#: or a line ending in the verdict after a bound, as ``≤ 0.3 s met``.
_TARGET = re.compile(r"^\s*\[(met|MISSED)\]\s+(.+?)\s*$")
_TRAILING = re.compile(r"^\s*(.*?\S)\s+((?:≤|<|≥|>=|<=)\s*\S+(?:\s+\S+)?)\s+(met|MISSED)\s*$")

#: The whole command's target: every benchmark in under 10 minutes, s.
TOTAL_TARGET_S = 600.0

#: Versions reported in the machine's description (distribution names).
PACKAGES = ("numpy", "scipy", "scikit-learn", "control", "threadpoolctl", "gpff")


@dataclass(frozen=True)
class Outcome:
    """One benchmark's run.

    Attributes
    ----------
    name : str
        Benchmark name (``bench_<name>.py``).
    argv : tuple of str
        The command as shown on the page.
    returncode : int or None
        Exit status; ``None`` when it was stopped at the timeout.
    wall_s : float
        Wall time of the process, s.
    peak_rss_bytes : int
        Maximum resident set size of the process and of its waited-for children, bytes.
    stdout : str
        Its standard output (paths made relative, see the module docstring).
    stderr : str
        Its standard error (same).
    """

    name: str
    argv: tuple[str, ...]
    returncode: int | None
    wall_s: float
    peak_rss_bytes: int
    stdout: str
    stderr: str

    @property
    def ok(self) -> bool:
        """Whether the benchmark exited with status 0."""
        return self.returncode == 0

    @property
    def targets(self) -> list[tuple[str, bool]]:
        """The targets its output states, as (description with the measured value, met)."""
        return targets(self.stdout)


def targets(text: str) -> list[tuple[str, bool]]:
    """Targets stated in a benchmark's output, in order: (description with the measured value, met).

    Parameters
    ----------
    text : str
        The benchmark's standard output.

    Returns
    -------
    list of (str, bool)
    """
    found = []
    for line in text.splitlines():
        if match := _TARGET.match(line):
            found.append((match.group(2), match.group(1) == "met"))
        elif match := _TRAILING.match(line):  # "label  time [baseline ratio]  ≤ 1 s met": the first number is the time
            words, bound = match.group(1).split(), match.group(2)
            numbers: list[str] = []
            while words and re.fullmatch(r"[\d.,]+x?", words[-1]):
                numbers.insert(0, words.pop())
            unit = bound.split()[-1] if len(bound.split()) > 1 else ""
            measured = f"{numbers[0]} {unit}".strip() if numbers else "see the output"
            found.append((f"{' '.join(words)} {bound}: {measured}", match.group(3) == "met"))
    return found


def _clean(text: str) -> str:
    """Write the checkout's and the interpreter's absolute paths as ``<repo>`` and ``<python>``."""
    return text.replace(sys.executable, "<python>").replace(str(ROOT), "<repo>")


def _environment() -> dict[str, str]:
    env = dict(os.environ)
    src = ROOT / "src"
    if (src / "gpff").is_dir():
        env["PYTHONPATH"] = os.pathsep.join([str(src), *filter(None, [env.get("PYTHONPATH")])])
    return env


def run_one(name: str, quick: bool, timeout_s: float) -> Outcome:
    """Run ``benchmarks/bench_<name>.py`` in a new process; time it and read its peak memory.

    Parameters
    ----------
    name : str
        A key of :data:`BENCHMARKS`.
    quick : bool
        Pass ``--quick`` when the benchmark supports it.
    timeout_s : float
        Stop the benchmark (and report it as failed) after this wall time, s.

    Returns
    -------
    Outcome
        Exit status, wall time, peak memory and captured output.
    """
    script = HERE / f"bench_{name}.py"
    argv = [sys.executable, str(script), *(["--quick"] if quick and name in QUICK else [])]
    shown = ("python", f"benchmarks/{script.name}", *argv[2:])
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        start = time.perf_counter()
        proc = subprocess.Popen(argv, cwd=ROOT, env=_environment(), stdout=out, stderr=err, start_new_session=True)
        returncode: int | None = None
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                wall = time.perf_counter() - start
                returncode = os.waitstatus_to_exitcode(status)
                break
            if time.perf_counter() - start > timeout_s:
                os.killpg(proc.pid, signal.SIGKILL)
                _, status, usage = os.wait4(proc.pid, 0)
                wall = time.perf_counter() - start
                break
            time.sleep(0.05)
        proc.returncode = returncode if returncode is not None else -signal.SIGKILL  # reaped by wait4
        out.seek(0)
        err.seek(0)
        stdout = out.read().decode("utf-8", errors="replace")
        stderr = err.read().decode("utf-8", errors="replace")
    if returncode is None:
        stderr += f"\nstopped after {timeout_s:g} s (--timeout)\n"
    peak = usage.ru_maxrss * (1 if sys.platform == "darwin" else 1024)  # Linux reports KiB, macOS bytes
    return Outcome(name, shown, returncode, wall, peak, _clean(stdout), _clean(stderr))


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("model name", "Hardware", "Processor"):
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _memory_bytes() -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("MemTotal:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        if package == "gpff":  # a source tree without an installed distribution
            text = (ROOT / "src" / "gpff" / "__init__.py").read_text(encoding="utf-8")
            for line in text.splitlines():
                if line.startswith("__version__"):
                    return line.split("=", 1)[1].strip().strip("\"'") + " (source tree)"
        return "not installed"


def _git_commit() -> str:
    try:
        done = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True, timeout=10
        )
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True, text=True
        )
        return done.stdout.strip() + (" (with uncommitted changes)" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def machine() -> list[tuple[str, str]]:
    """The machine's description as (label, value) rows."""
    cores = os.cpu_count() or 0
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else cores
    memory = _memory_bytes()
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "unknown"
    rows = [
        ("date", dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")),
        ("CPU", _cpu_model()),
        ("cores", f"{cores} logical, {usable} usable by this process"),
        ("memory", "unknown" if memory is None else f"{memory / 2**30:.1f} GiB"),
        ("load average at start (1, 5, 15 min)", load),
        ("OS", f"{platform.system()} {platform.release()} ({platform.machine()})"),
        ("Python", f"{platform.python_implementation()} {platform.python_version()}"),
    ]
    rows += [(package, _version(package)) for package in PACKAGES]
    rows.append(("git commit", _git_commit()))
    return rows


def budget(outcome: Outcome) -> str:
    """The benchmark's wall-time budget (s), marked "exceeded" when its run took longer."""
    limit = BUDGET_S.get(outcome.name)
    if limit is None:
        return ""
    return f"{limit:g}" + (" (exceeded)" if outcome.wall_s > limit else "")


def render(outcomes: list[Outcome], rows: list[tuple[str, str]], command: str, total_s: float) -> str:
    """The Markdown page of the results."""
    lines = [
        "# Performance",
        "",
        "<!-- Generated by `python -m benchmarks`; do not edit by hand: rerun the command. -->",
        "",
        "This page is written by the benchmark command, never by hand. Regenerate it from the repository root with",
        "",
        "```",
        command,
        "```",
        "",
        "(`--only NAME[,NAME]` runs a subset, `--quick` reduced sizes where a benchmark supports it, `--out PATH`",
        "writes elsewhere). Each benchmark is a script `benchmarks/bench_NAME.py` run as its own process; its",
        "output is shown verbatim below (absolute paths of the checkout and of the interpreter written as",
        "`<repo>` and `<python>`). Ratios in the outputs are measured in the same run as the numbers they compare.",
        "The wall time is that of the whole process (imports, set-up and repeats included); the peak memory is",
        "the maximum resident set size of the process and of the processes it started.",
        "",
        "## Machine",
        "",
        "| | |",
        "|---|---|",
        *[f"| {label} | {value} |" for label, value in rows],
        "",
        "## Summary",
        "",
        "| benchmark | what it measures | status | targets met | wall time [s] | budget [s] | peak memory [MiB] |",
        "|---|---|---|---|---:|---:|---:|",
    ]
    for o in outcomes:
        status = "ok" if o.ok else ("timed out" if o.returncode is None else f"FAILED (exit {o.returncode})")
        met = sum(ok for _, ok in o.targets)
        count = f"{met} of {len(o.targets)}" + ("" if met == len(o.targets) else " (MISSED)") if o.targets else "none"
        lines.append(
            f"| [{o.name}](#{o.name}) | {BENCHMARKS[o.name]} | {status} | {count} | {o.wall_s:.1f} | "
            f"{budget(o)} | {o.peak_rss_bytes / 2**20:.0f} |"
        )
    complete = [o.name for o in outcomes] == list(BENCHMARKS)
    lines += ["", f"Total wall time of the command: {total_s:.1f} s.", ""]
    rows_targets = [(f"[{o.name}](#{o.name})", what, ok) for o in outcomes for what, ok in o.targets]
    if complete:  # the whole command's own target, judged only when every benchmark ran
        rows_targets.append(
            ("the command", f"all benchmarks < {TOTAL_TARGET_S:g} s: {total_s:.0f} s", total_s < TOTAL_TARGET_S)
        )
    if rows_targets:
        lines += [
            "### Targets",
            "",
            "Every speed target a benchmark states, with the value measured in this run.",
            "",
            "| benchmark | target: measured | verdict |",
            "|---|---|---|",
            *[
                f"| {name} | {what.replace('|', '/')} | {'met' if ok else '**MISSED**'} |"
                for name, what, ok in rows_targets
            ],
            "",
        ]
    for o in outcomes:
        lines += [
            f"## {o.name}",
            "",
            f"`{' '.join(o.argv)}` — {BENCHMARKS[o.name]}.",
            "",
            f"Wall time {o.wall_s:.1f} s, peak memory {o.peak_rss_bytes / 2**20:.0f} MiB"
            + ("." if o.ok else f"; **failed** ({'timed out' if o.returncode is None else f'exit {o.returncode}'})."),
            "",
            "```text",
            o.stdout.rstrip("\n") or "(no output)",
            "```",
            "",
        ]
        if not o.ok and o.stderr.strip():
            tail = o.stderr.rstrip("\n").splitlines()[-40:]
            lines += ["Standard error (last lines):", "", "```text", *tail, "```", ""]
    return "\n".join(lines).rstrip("\n") + "\n"


def _names(text: str) -> list[str]:
    names = [n.strip().removeprefix("bench_").removesuffix(".py") for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown benchmark(s) {', '.join(unknown) or '(none given)'}; --only takes names from: "
            + ", ".join(BENCHMARKS)
        )
    return names


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks, write the page, return the exit status (1 if any benchmark failed)."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    parser.add_argument("--only", type=_names, metavar="NAME[,NAME]", help="run these benchmarks only")
    parser.add_argument("--quick", action="store_true", help="reduced sizes where supported: " + ", ".join(QUICK))
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "performance.md", help="the page to write")
    parser.add_argument("--timeout", type=float, default=900.0, help="stop a benchmark after this many s (900)")
    parser.add_argument("--list", action="store_true", help="list the benchmarks and exit")
    args = parser.parse_args(argv)
    if args.list:
        for name, what in BENCHMARKS.items():
            print(f"{name:<11} {what}")
        return 0
    names = args.only or list(BENCHMARKS)
    missing = [n for n in names if not (HERE / f"bench_{n}.py").is_file()]
    if missing:
        parser.error(f"no script benchmarks/bench_{missing[0]}.py")
    command = "python -m benchmarks" + (f" --only {','.join(names)}" if args.only else "")
    command += " --quick" if args.quick else ""
    rows = machine()
    outcomes = []
    started = time.perf_counter()
    for name in names:
        print(f"[benchmarks] {name} ...", file=sys.stderr, flush=True)
        outcome = run_one(name, args.quick, args.timeout)
        outcomes.append(outcome)
        verdict = "ok" if outcome.ok else "FAILED"
        print(
            f"[benchmarks] {name}: {verdict}, {outcome.wall_s:.1f} s, {outcome.peak_rss_bytes / 2**20:.0f} MiB",
            file=sys.stderr,
            flush=True,
        )
    total = time.perf_counter() - started
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(render(outcomes, rows, command, total), encoding="utf-8")
    failed = [o.name for o in outcomes if not o.ok]
    print(f"[benchmarks] wrote {args.out} ({total:.1f} s)", file=sys.stderr)
    if failed:
        print(f"[benchmarks] failed: {', '.join(failed)} (see {args.out})", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
