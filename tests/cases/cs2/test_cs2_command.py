"""``gpff cs2``: registered, its help without the numerical stack, bad input refused with exit 2 and nothing written."""

from __future__ import annotations

import subprocess
import sys

import pytest

from gpff.cases import COMMANDS


def _gpff(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gpff.cli", *args], capture_output=True, text=True)


def test_cs2_is_registered_and_documents_its_options():
    assert COMMANDS["cs2"] == "gpff.cases.cs2.command"
    out = _gpff("cs2", "--help")
    assert out.returncode == 0
    for option in ("--out", "--seed", "--jobs", "--quick", "--design"):
        assert option in out.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [(["--seed", "-1"], "seed"), (["--jobs", "0"], "--jobs"), (["--design", "x"], "--design")],
)
def test_bad_input_exits_2_and_writes_nothing(tmp_path, args, message):
    out = tmp_path / "results"
    result = _gpff("cs2", "--quick", "--out", str(out), *args)
    assert result.returncode == 2
    assert message in result.stderr
    assert not out.exists()


def test_an_out_file_is_refused(tmp_path):
    target = tmp_path / "file"
    target.write_text("keep", encoding="utf-8")
    result = _gpff("cs2", "--quick", "--out", str(target))
    assert result.returncode == 2 and "--out" in result.stderr
    assert target.read_text(encoding="utf-8") == "keep"
