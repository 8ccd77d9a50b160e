"""``python -m benchmarks``: runs the chosen benchmarks in their own processes and writes the results page.

The cheapest benchmark (bench_trajectory, a few seconds) runs for real; a failing benchmark is simulated
by stand-in scripts in a copy of the benchmarks package (one exits non-zero, one succeeds).
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), *filter(None, [env.get("PYTHONPATH")])])
    return subprocess.run(
        [sys.executable, "-m", "benchmarks", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=120
    )


def _section(page: str, name: str) -> str:
    match = re.search(rf"^## {name}\n(.*?)(?=^## |\Z)", page, flags=re.MULTILINE | re.DOTALL)
    assert match, f"no section '## {name}' in the page:\n{page}"
    return match.group(1)


def test_only_one_benchmark_writes_the_page(tmp_path: Path) -> None:
    out = tmp_path / "perf.md"
    done = _run(["--only", "trajectory", "--out", str(out)], cwd=ROOT)
    assert done.returncode == 0, done.stderr
    page = out.read_text(encoding="utf-8")
    assert page.startswith("# Performance\n")
    assert "do not edit by hand" in page
    assert "```\npython -m benchmarks --only trajectory\n```" in page  # the command that regenerates it
    machine = _section(page, "Machine")
    for label in ("date", "CPU", "cores", "memory", "Python", "numpy", "scipy", "scikit-learn", "control"):
        assert re.search(rf"^\| {re.escape(label)} \| \S", machine, flags=re.MULTILINE), label
    assert re.search(r"^\| numpy \| \d+\.\d+", machine, flags=re.MULTILINE)
    # exactly the chosen benchmark, with its wall time and peak memory
    assert re.findall(r"^## (\w+)$", page, flags=re.MULTILINE) == ["Machine", "Summary", "trajectory"]
    section = _section(page, "trajectory")
    wall, peak = re.search(r"Wall time (\d+\.\d) s, peak memory (\d+) MiB\.", section).groups()
    assert float(wall) > 0 and 20 < int(peak) < 10_000  # a Python process with numpy is tens of MiB at least
    # its output verbatim in a code block: the lines bench_trajectory prints
    block = re.search(r"```text\n(.*?)\n```", section, flags=re.DOTALL).group(1)
    assert re.match(r"fourth_order CS1 \(N = 654\): \d+\.\d\d ms\n", block)
    assert len(re.findall(r"^(CS1|long 5th order|slow 4th order): evaluate\(n=\d\)", block, flags=re.MULTILINE)) == 3
    assert "| [trajectory](#trajectory) |" in _section(page, "Summary")
    assert "ok" in _section(page, "Summary")


def test_a_failing_benchmark_is_reported_and_the_exit_status_is_non_zero(tmp_path: Path) -> None:
    package = tmp_path / "benchmarks"
    package.mkdir()
    for name in ("__init__.py", "__main__.py"):
        shutil.copy(ROOT / "benchmarks" / name, package / name)
    # a stand-in for bench_gp.py that prints a line, then fails
    (package / "bench_gp.py").write_text(
        "import sys\nprint('half way')\nsys.exit('broken on purpose: no data')\n", encoding="utf-8"
    )
    (package / "bench_cli.py").write_text("print('fine')\n", encoding="utf-8")  # and one that succeeds
    out = tmp_path / "perf.md"
    done = _run(["--only", "gp,cli", "--out", str(out)], cwd=tmp_path)
    assert done.returncode == 1, done.stderr
    assert "failed: gp" in done.stderr
    page = out.read_text(encoding="utf-8")  # written although a benchmark failed
    gp = _section(page, "gp")
    assert "**failed** (exit 1)" in gp
    assert "half way" in gp and "broken on purpose: no data" in gp  # its output and its standard error
    assert "FAILED (exit 1)" in _section(page, "Summary")
    cli = _section(page, "cli")
    assert "```text\nfine\n```" in cli and "**failed**" not in cli


def test_unknown_benchmark_name_is_refused_with_the_valid_names(tmp_path: Path) -> None:
    done = _run(["--only", "nope", "--out", str(tmp_path / "perf.md")], cwd=ROOT)
    assert done.returncode == 2
    assert "unknown benchmark(s) nope" in done.stderr and "trajectory" in done.stderr
    assert not (tmp_path / "perf.md").exists()


def test_stated_targets_are_collected_into_the_summary_and_the_targets_table(tmp_path: Path) -> None:
    package = tmp_path / "benchmarks"
    package.mkdir()
    for name in ("__init__.py", "__main__.py"):
        shutil.copy(ROOT / "benchmarks" / name, package / name)
    # stand-ins: the [met]/[MISSED] form of benchmarks/_common.py, and a verdict after a bound (bench_cli's form)
    (package / "bench_loop.py").write_text(
        "print('problem: N = 10')\n"
        "print('  [met] simulate >= 50x faster: 204x')\n"
        "print('  [MISSED] SG on 10 columns < 50 ms: 50.54 ms')\n",
        encoding="utf-8",
    )
    (package / "bench_cli.py").write_text(
        "print('  gpff --version                         0.151  ≤ 0.3 s met')\nprint('no target on this line')\n",
        encoding="utf-8",
    )
    (package / "bench_gp.py").write_text("print('a benchmark without targets')\n", encoding="utf-8")
    out = tmp_path / "perf.md"
    done = _run(["--only", "loop,cli,gp", "--out", str(out)], cwd=tmp_path)
    assert done.returncode == 0, done.stderr  # a missed target is reported, not a failure of the command
    page = out.read_text(encoding="utf-8")
    summary = _section(page, "Summary")
    assert re.search(r"^\| \[loop\]\(#loop\) \| [^|]+ \| ok \| 1 of 2 \(MISSED\) \|", summary, flags=re.MULTILINE)
    assert re.search(r"^\| \[cli\]\(#cli\) \| [^|]+ \| ok \| 1 of 1 \|", summary, flags=re.MULTILINE)
    assert re.search(r"^\| \[gp\]\(#gp\) \| [^|]+ \| ok \| none \|", summary, flags=re.MULTILINE)
    rows = re.findall(r"^\| \[(\w+)\]\(#\w+\) \| ([^|]+) \| ([^|]+) \|$", summary, flags=re.MULTILINE)
    assert rows == [
        ("loop", "simulate >= 50x faster: 204x", "met"),
        ("loop", "SG on 10 columns < 50 ms: 50.54 ms", "**MISSED**"),
        ("cli", "gpff --version ≤ 0.3 s: 0.151 s", "met"),
    ]


def test_every_benchmark_has_a_script_and_a_budget_within_the_commands_ten_minutes() -> None:
    spec = importlib.util.spec_from_file_location("benchmarks_main", ROOT / "benchmarks" / "__main__.py")
    assert spec and spec.loader
    main = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = main  # its dataclass looks its module up there
    try:
        spec.loader.exec_module(main)
    finally:
        del sys.modules[spec.name]
    assert set(main.BUDGET_S) == set(main.BENCHMARKS)
    assert sum(main.BUDGET_S.values()) <= main.TOTAL_TARGET_S == 600
    for name in main.BENCHMARKS:
        assert (ROOT / "benchmarks" / f"bench_{name}.py").is_file(), name
