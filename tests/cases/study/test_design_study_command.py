"""Tests of ``gpff study design`` (gpff.cases.study.design.command): option checks, light parsing, a quick run."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from gpff.cli import main

HEAVY = ("numpy", "scipy", "sklearn", "control", "matplotlib", "pydantic", "tqdm", "threadpoolctl")

_PARSE_ONLY = """
import json, sys
from gpff.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] in {heavy})))
"""


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--runs", "0"], "--runs must be an integer from 1 to 10000, got 0"),
        (["--runs", "10001"], "--runs must be an integer from 1 to 10000"),
        (["--runs", "many"], "--runs must be an integer"),
        (["--jobs", "0"], "--jobs must be an integer from 1 to 256"),
        (["--jobs", "1.5"], "--jobs must be an integer"),
        (["--seed", "-1"], "--seed must be an integer from 0"),
        (["--jobs", "2", "--scheduler", "tcp://127.0.0.1:8786"], "not both"),
        (["--scheduler", " "], "must be SCHEME://HOST:PORT"),
        (["--noise-std", "nan"], "--noise-std must be a finite number"),
        (["--noise-std=-1e-9"], "--noise-std must be a finite number"),
    ],
)
def test_bad_options_are_one_line_errors_with_exit_2(argv, message, capsys, tmp_path):
    assert main(["study", "design", "--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists()


def test_out_must_be_a_folder(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["study", "design", "--quick", "--out", str(f)]) == 2
    assert "is a file" in capsys.readouterr().err


def test_an_unanswered_scheduler_is_a_one_line_error_before_anything_is_written(tmp_path, capsys):
    import socket

    import dask

    with socket.socket() as s:  # a loopback port just freed: nobody listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "out"
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        code = main(["study", "design", "--quick", "--scheduler", f"tcp://127.0.0.1:{port}", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("gpff: error: no Dask scheduler answered") and err.count("\n") == 1
    assert not out.exists()


def test_study_without_a_study_lists_them(capsys):
    assert main(["study"]) == 0
    assert "design" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["study", "--help"], ["study", "design", "--help"]])
def test_parsing_imports_none_of_the_numerical_stack(argv):
    code = _PARSE_ONLY.format(heavy=repr(set(HEAVY)))
    out = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
    assert "usage: gpff study" in out.stdout


def test_quick_run_writes_metrics_report_and_figures(tmp_path, capsys):
    assert main(["study", "design", "--quick", "--runs", "2", "--seed", "5", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    metrics = json.loads((tmp_path / "metrics.json").read_text(encoding="utf-8"))
    assert metrics["runs"] == 2 and metrics["seed"] == 5 and len(metrics["positions_m"]) == 51
    assert metrics["winner"]["worst_case_error_m"]["statement"] in out
    assert set(metrics["timings_s"]) >= {"evaluation_sweep", "runs", "report", "command_total"}
    assert (tmp_path / "report.html").stat().st_size > 10_000
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == sorted(
        f"{n}.{ext}"
        for n in ("worst_case_error", "end_error", "worst_case_ratio", "error_over_position")
        for ext in ("png", "svg")
    )
