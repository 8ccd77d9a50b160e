"""Tests of the gpff console script: the command registry and a parser that imports nothing heavy."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys

import pytest

from gpff import __version__
from gpff.cases import COMMANDS
from gpff.cli import main

#: The numerical stack, imported only by commands that run.
HEAVY = ("numpy", "scipy", "sklearn", "control", "matplotlib", "pydantic", "tqdm", "threadpoolctl")


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert __version__ in capsys.readouterr().out


def test_help_lists_commands(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert all(name in out for name in (*COMMANDS, "campaign"))


def test_console_script_runs_as_module():
    out = subprocess.run([sys.executable, "-m", "gpff.cli", "--version"], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"gpff {__version__}"


def test_no_command_prints_help_and_names_the_main_job(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    assert "cs1" in out and "campaign" in out


def test_cs1_out_must_be_a_folder(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["cs1", "--quick", "--out", str(f)]) == 2
    assert "is a file" in capsys.readouterr().err


def test_every_registered_case_has_a_command_module():
    assert list(COMMANDS) == ["cs1", "cs2", "demo", "study"]
    for name, module in COMMANDS.items():
        command = importlib.import_module(module)
        assert callable(command.add_parser) and callable(command.run), name
        assert module == f"gpff.cases.{name}.command"  # one package per case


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
    "argv",
    [
        ["--version"],
        ["--help"],
        ["cs1", "--help"],
        ["demo", "--help"],
        ["campaign", "--help"],
        ["campaign", "status", "--help"],
        ["campaign", "ingest", "--help"],
    ],
)
def test_parsing_imports_none_of_the_numerical_stack(argv):
    """The parser is built from light modules: a command imports NumPy & co. only when it runs."""
    code = _PARSE_ONLY.format(heavy=repr(set(HEAVY)))
    out = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


def test_a_running_command_does_import_the_stack():
    """The check above can fail: the same probe after running a command sees NumPy."""
    code = _PARSE_ONLY.format(heavy=repr(set(HEAVY)))
    out = subprocess.run([sys.executable, "-c", code, "demo", "--trials", "1"], capture_output=True, text=True)
    assert "numpy" in json.loads(out.stdout.strip().splitlines()[-1])
