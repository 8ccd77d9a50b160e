"""The wirebonder twin as a campaign machine and model kind: examples/wirebonder-campaign.toml, reduced, end to end.

A reduced copy of the example (3 positions, 4 trials, a 5 x 5 grid) runs through ``gpff campaign
init/run/status`` in process; the learned x acceleration parameter at a position must be the
twin's moving mass scaled by K_nominal/K_x(p) (what the ripple makes of it, eq. (31)), and bad
wirebonder settings are refused at init naming the key, creating nothing.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from gpff.campaign.config import ConfigError, parse_config
from gpff.campaign.engine import Campaign
from gpff.cli import main
from gpff.machines.wirebonder import WirebonderParams, kmfc_x

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "wirebonder-campaign.toml"


@pytest.fixture
def gpff(capsys):
    def run(*args):
        capsys.readouterr()
        rc = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return rc, out, err

    return run


def user_error(rc, err, *words):
    assert rc == 2 and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1 and err.startswith("gpff: error: "), err
    for word in words:
        assert word in err, f"{word!r} not in {err!r}"


def _reduced(**replace: str) -> str:
    text = EXAMPLE.read_text(encoding="utf-8")
    edits = {
        "trials = 20": "trials = 4",
        "data_trials = [13, 20]": "data_trials = [3, 4]",
        "step = [0.00125, 0.001]": "step = [0.0125, 0.01]",
        "n_positions = 15": "n_positions = 3",
        "min_positions_to_fit = 4": "min_positions_to_fit = 3",
        **replace,
    }
    for old, new in edits.items():
        assert old in text, old
        text = text.replace(old, new)
    return text


def test_the_example_is_a_valid_configuration():
    cfg = parse_config(EXAMPLE.read_text(encoding="utf-8"))
    assert cfg.reference.n_axes == 2 and cfg.domain.dim == 2 and cfg.machine.kind == "wirebonder"
    assert cfg.ilc.trials == 20 and (cfg.ilc.data_first, cfg.ilc.data_last) == (13, 20) and cfg.stop.n_positions == 15


def test_a_reduced_wirebonder_campaign_learns_the_rippled_mass(tmp_path, gpff):
    config = tmp_path / "wb.toml"
    config.write_text(_reduced(), encoding="utf-8")
    directory = tmp_path / "wb"
    assert gpff("campaign", "init", directory, "--config", config)[0] == 0
    rc, _, err = gpff("campaign", "run", directory)
    assert rc == 0, err
    rc, out, err = gpff("campaign", "status", directory, "--json")
    assert rc == 0 and json.loads(out)["finished"], err
    with Campaign.open(directory) as c:
        x, y = c.training_data()
    assert x.shape[1] == 2 and y.shape[1] == 5 and len(np.unique(x, axis=0)) == 3
    params = WirebonderParams()
    mass_x = params.mass_x + params.mass_y + params.mass_head
    expected = mass_x * params.k_nominal_x / kmfc_x(x, params)
    np.testing.assert_allclose(y[:, 0], expected, rtol=0.01)  # ILC's estimate of m K0/K(p), 4 trials, with noise


@pytest.mark.parametrize(
    ("replace", "words"),
    [
        (
            {"# [machine.wirebonder]": "[machine.wirebonder]", "# ripple_x = [0.04, 0.012]": "ripple_x = [1.2, 0.0]"},
            ["machine.wirebonder.ripple_x", "below 100 %"],
        ),
        (
            {"# [machine.wirebonder]": "[machine.wirebonder]", "# magnet_pitch_x = 0.032": "magnet_pitch_x = -0.01"},
            ["machine.wirebonder.magnet_pitch_x"],
        ),
        ({"upper = [0.025, 0.020]": "upper = [0.03, 0.020]"}, ["reaches beyond the wirebonder's x stroke"]),
        ({'kind = "wirebonder"           #': 'kind = "wirebonder"\nlenght = 1 #'}, ["lenght"]),
        (
            {"# [machine.wirebonder]": "[machine.wirebonder]", "# magnet_pitch_x = 0.032": "bandwidth_x = 2000.0"},
            ["machine.wirebonder.bandwidth_x", "reference.ts"],
        ),
    ],
)
def test_bad_wirebonder_settings_are_refused_at_init(replace, words, tmp_path, gpff):
    config = tmp_path / "wb.toml"
    config.write_text(_reduced(**replace), encoding="utf-8")
    rc, _, err = gpff("campaign", "init", tmp_path / "wb", "--config", config)
    user_error(rc, err, *words)
    assert not (tmp_path / "wb").exists()


def test_a_single_axis_reference_is_refused_for_the_wirebonder():
    text = _reduced()
    text = re.sub(r"distance = \[[^\]]*\]", "distance = 1.875e-4", text)
    text = re.sub(r"axes = \[[^\]]*\]\n", "", text)
    text = re.sub(r"terms = \[.*?\n\]", "derivatives = [2, 1]", text, flags=re.DOTALL)
    with pytest.raises(ConfigError, match="moves two axes"):
        parse_config(text)
