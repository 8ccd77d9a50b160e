"""Every command that records something keeps the status: ``gpff campaign status`` then fits nothing.

Checked as a user meets it: each command a new process, and the status after it answered without
importing scikit-learn (no GP fitted), equal to the status computed from scratch.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from gpff.campaign.engine import Campaign
from gpff.campaign.status import compute_status

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from fx_target import answer  # noqa: E402  (the test's real-time target, a plain helper module)


def _gpff(*args: str | Path) -> tuple[str, bool]:
    """stdout of ``gpff ARGS`` in a new process, and whether it imported scikit-learn."""
    code = (
        "import sys; from gpff.cli import main; rc = main(sys.argv[1:]); "
        "print('sklearn' in sys.modules, file=sys.stderr); raise SystemExit(rc)"
    )
    run = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True, check=True)
    return run.stdout, run.stderr.strip().splitlines()[-1] == "True"


def _status_fits_nothing(directory: Path) -> None:
    out, imported = _gpff("campaign", "status", directory, "--json")
    assert not imported, "the status was computed, not answered from the store"
    with Campaign.open(directory, readonly=True) as c:
        assert json.loads(out) == json.loads(json.dumps(compute_status(c)))


def test_next_and_ingest_keep_the_status(tmp_path, campaign_config):
    directory = tmp_path / "real"
    _gpff("campaign", "init", directory, "--config", campaign_config("fx.toml", ".npz"))
    request, _ = _gpff("campaign", "next", directory)
    _status_fits_nothing(directory)
    answer(Path(request.strip()), directory / "inbox", 0, {"seed": 5, "noise_std": 1e-9, "suffix": ".npz"})
    measured = next((directory / "inbox").glob("*.measured.npz"))
    _gpff("campaign", "ingest", directory, measured)
    _status_fits_nothing(directory)


def test_append_without_refit_records_only_and_the_next_status_computes(tmp_path, campaign_config):
    directory = tmp_path / "c"
    _gpff("campaign", "init", directory, "--config", campaign_config())
    estimates = tmp_path / "e.csv"
    estimates.write_text("-0.1,0.157,1.1e-5\n0.0,0.158,1.0e-5\n0.1,0.157,1.2e-5\n", encoding="utf-8")
    out, imported = _gpff("campaign", "append", "--no-refit", directory, estimates)
    assert "appended 3 estimate(s)" in out and not imported  # nothing fitted
    out, imported = _gpff("campaign", "status", directory, "--json")
    assert imported  # the status was computed now
    with Campaign.open(directory, readonly=True) as c:
        assert json.loads(out) == json.loads(json.dumps(compute_status(c)))
        assert c.store.gp_data_count() == 3
    _status_fits_nothing(directory)  # and kept
