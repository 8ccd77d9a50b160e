"""Library warnings at the command line: one line per kind, in words, with the setting to change.

scikit-learn's ConvergenceWarning, SciPy's BadCoefficients and NumPy's overflow RuntimeWarnings are
issued here by the libraries themselves (no hand-made instances), put into words by
:func:`gpff.cli.warning_lines`, and, end to end, a command whose GP fit sits at a bound prints the
ConvergenceWarning as one 'gpff: warning: …' line without a file:line.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import scipy.signal

from gpff.campaign.engine import CampaignWarning
from gpff.cli import main, warning_lines

TEMPLATE = Path(__file__).parent / "campaign" / "data" / "small-campaign.toml"


def _caught(*issue) -> list[warnings.WarningMessage]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for call in issue:
            call()
    return caught


def _overflow() -> None:
    np.float64(1e300) * np.float64(1e300)


def _bad_coefficients() -> None:
    scipy.signal.normalize([1e-20, 1.0], [1.0, 1.0])  # a numerator whose leading coefficient is ~0


def _convergence() -> None:
    from sklearn.exceptions import ConvergenceWarning

    warnings.warn("parameter 1: the fitted noise variance is at its lower bound", ConvergenceWarning, stacklevel=1)


def test_each_library_warning_is_put_into_words_with_the_setting_to_change():
    lines = warning_lines(_caught(_overflow, _bad_coefficients, _convergence))
    assert len(lines) == 3, lines
    overflow, bad, convergence = lines
    assert overflow.startswith("gpff: warning: a computation left the range of float64") and "overflow" in overflow
    assert "[reference]" in overflow
    assert bad.startswith("gpff: warning: a transfer function") and "bandwidth_hz" in bad and "reference.ts" in bad
    assert convergence.startswith("gpff: warning: the GP hyperparameter fit did not converge (parameter 1")
    assert "gp.n_restarts" in convergence
    for line in lines:  # no file:line, no class names of the libraries
        assert ".py:" not in line and "RuntimeWarning" not in line and "Warning:" not in line


def test_a_kind_is_shown_once_and_campaign_warnings_keep_their_words():
    caught = _caught(
        _overflow,
        _overflow,
        _overflow,
        lambda: warnings.warn("the measured error is identically zero", CampaignWarning, stacklevel=1),
        lambda: warnings.warn("the measured error is identically zero", CampaignWarning, stacklevel=1),
    )
    lines = warning_lines(caught)
    assert len(lines) == 3, lines
    assert lines[0].endswith("(warned 3 times)")
    assert lines[1:] == ["gpff: warning: the measured error is identically zero"] * 2
    assert warning_lines([]) == []


def _new_campaign(tmp_path: Path) -> Path:
    """A campaign of the template on the simulated beam, initialised by the command line."""
    config = tmp_path / "c.toml"
    config.write_text(TEMPLATE.read_text(encoding="utf-8") + '\n[machine]\nkind = "beam"\nnoise_std = 1e-9\n')
    directory = tmp_path / "c"
    assert main(["campaign", "init", str(directory), "--config", str(config)]) == 0
    return directory


def _undetermined_noise(tmp_path: Path) -> Path:
    """Equal estimates at two positions: nothing determines the noise, its fit ends on the lower bound."""
    estimates = tmp_path / "e.csv"
    estimates.write_text("0.0,0.15,1e-5\n0.1,0.15,1e-5\n", encoding="utf-8")
    return estimates


def test_a_command_prints_the_gp_convergence_warning_as_one_line(tmp_path, capsys):
    directory = _new_campaign(tmp_path)
    estimates = _undetermined_noise(tmp_path)
    assert main(["campaign", "append", str(directory), str(estimates)]) == 0
    capsys.readouterr()
    assert main(["campaign", "status", str(directory)]) == 0
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert lines and all(line.startswith("gpff: warning: ") for line in lines), err
    assert any("GP hyperparameter fit did not converge" in line and "gp.n_restarts" in line for line in lines), err
    assert "ConvergenceWarning" not in err and ".py:" not in err and len(lines) == len(set(lines))


def test_a_kept_status_warns_as_the_computed_one_did(tmp_path):
    """append keeps the status (its fit warned, silently); status answers from the store and prints the
    warning, each time, in a new process that does not import scikit-learn for it."""
    import subprocess
    import sys

    directory = _new_campaign(tmp_path)
    estimates = _undetermined_noise(tmp_path)

    def gpff(*args: str) -> tuple[str, bool]:
        code = (
            "import sys; from gpff.cli import main; rc = main(sys.argv[1:]); "
            "print('sklearn' in sys.modules, file=sys.stderr); raise SystemExit(rc)"
        )
        run = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, check=True)
        *lines, imported = run.stderr.strip().splitlines()
        return "\n".join(lines), imported == "True"

    appended, _ = gpff("campaign", "append", str(directory), str(estimates))
    assert appended == ""  # the refit's warnings are the status's to report
    first, first_imports = gpff("campaign", "status", str(directory))
    second, second_imports = gpff("campaign", "status", str(directory))
    assert "GP hyperparameter fit did not converge" in first and first == second
    assert not first_imports and not second_imports  # answered from the store: no fit, no scikit-learn


def test_a_status_after_a_fit_in_the_same_process_keeps_the_fits_warnings(tmp_path, capsys):
    """The GPs fitted first (and cached) in a process: the status computed next still keeps their warning."""
    import warnings

    from gpff.campaign.engine import Campaign

    directory = _new_campaign(tmp_path)
    estimates = _undetermined_noise(tmp_path)
    with Campaign.open(directory) as c:
        c.append_file(estimates)
        with warnings.catch_warnings(record=True) as fit:
            warnings.simplefilter("always")
            c.parameter_model()
        with warnings.catch_warnings(record=True) as status:
            warnings.simplefilter("always")
            c.status()  # the model is cached: no new fit, so no second warning in this process
    assert fit and not status
    capsys.readouterr()
    assert main(["campaign", "status", str(directory)]) == 0  # answered from the store
    assert "GP hyperparameter fit did not converge" in capsys.readouterr().err
