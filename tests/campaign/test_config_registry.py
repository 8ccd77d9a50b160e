"""Machine and ILC-model kinds come from a registry: a toy machine plugs in with one entry and runs a campaign."""

from __future__ import annotations

from typing import Literal

import control
import numpy as np
import pytest

from gpff.campaign.config import ConfigError, parse_config
from gpff.campaign.engine import Campaign
from gpff.campaign.schema import json_schema
from gpff.campaign.schema_base import NonNegative, Positive, key_field
from gpff.controllers import lead_controller
from gpff.loop import ClosedLoop
from gpff.machines.registry import (
    MachineConfig,
    ModelConfig,
    machine_kind,
    machine_kinds,
    model_kinds,
    register_machine,
    register_model,
    unregister_machine,
    unregister_model,
)
from gpff.machines.simulated import SimulatedMachine


class ToyMachineConfig(MachineConfig):
    """``kind = "toy"``: a rigid mass m(p) = mass + slope·p (kg) under a lead controller."""

    kind: Literal["toy"] = key_field("toy", "a toy machine")
    mass: Positive = key_field(1.0, "mass at p = 0", unit="kg")
    slope: float = key_field(0.0, "change of mass per m", unit="kg/m")
    noise_std: NonNegative = key_field(0.0, "measurement noise", unit="m")


class ToyModelConfig(ModelConfig):
    """``kind = "toy-mass"``: a rigid mass model."""

    kind: Literal["toy-mass"] = key_field("toy-mass", "a toy model")
    mass: Positive = key_field(1.0, "model mass", unit="kg")


BUILT: list[str] = []


def _mass_loop(mass: float, ts: float) -> ClosedLoop:
    return ClosedLoop(control.ss(control.tf([1.0], [mass, 0.0, 0.0])), lead_controller(1.0, 4.0), ts=ts)


def _toy_machine(section: ToyMachineConfig, ctx) -> SimulatedMachine:
    BUILT.append("machine")
    cfg = ctx.config
    return SimulatedMachine(
        lambda p: _mass_loop(section.mass + section.slope * float(p[0]), cfg.reference.ts),
        noise_std=section.noise_std,
        seed=cfg.seed,
        lower=cfg.domain.lower,
        upper=cfg.domain.upper,
        start_trial=ctx.start_trial,
    )


def _toy_model(section: ToyModelConfig, ts: float) -> ClosedLoop:
    BUILT.append("model")
    return _mass_loop(section.mass, ts)


@pytest.fixture
def toy():
    register_machine("toy", ToyMachineConfig, _toy_machine)
    register_model("toy-mass", ToyModelConfig, _toy_model)
    BUILT.clear()
    try:
        yield
    finally:
        unregister_machine("toy")
        unregister_model("toy-mass")


TOY = """
[campaign]
seed = 3
[machine]
kind = "toy"
mass = 1.0
slope = 2.0
[reference]
distance = 0.5e-3
vmax = 1e-3
amax = 1e-2
jmax = 0.25
smax = 20.0
ts = 1e-3
[basis]
derivatives = [2]
[model]
kind = "toy-mass"
mass = 1.0
[ilc]
trials = 3
[domain]
lower = [-0.1]
upper = [0.1]
step = [0.05]
[gp]
optimize = false
noise_variance = 1e-8
kernels = { type = "rbf", length_scale = 0.1, variance = 1.0 }
[design]
strategy = "positions"
positions = [[-0.1], [0.1]]
[stop]
n_positions = 2
"""


def test_a_toy_machine_kind_runs_a_campaign_from_toml(toy, tmp_path):
    cfg = parse_config(TOY)
    assert isinstance(cfg.machine, ToyMachineConfig) and cfg.machine.slope == 2.0
    assert parse_config(cfg.to_toml()) == cfg
    with Campaign.init(tmp_path / "c", cfg) as c:
        c.run(c.machine())
        assert c.status()["finished"]
        x, y = c.training_data()
    assert "machine" in BUILT and "model" in BUILT
    # the acceleration parameter is the toy's mass m(p) = 1 + 2 p (to the sampled basis' round-off)
    np.testing.assert_allclose(y[:, 0], 1.0 + 2.0 * x[:, 0], rtol=5e-3)
    with Campaign.open(tmp_path / "c") as again:  # the stored record parses with the kind registered
        assert again.config == cfg


def test_a_toy_kind_s_keys_are_checked_and_documented(toy):
    with pytest.raises(ConfigError, match=r"^machine\.mass must be > 0, got -1\.0$"):
        parse_config(TOY.replace("mass = 1.0\nslope", "mass = -1.0\nslope"))
    with pytest.raises(ConfigError, match=r"\[machine\]: unknown key noise_sd \(did you mean noise_std\?\)"):
        parse_config(TOY.replace("slope = 2.0", "slope = 2.0\nnoise_sd = 1e-9"))
    with pytest.raises(ConfigError, match=r'unknown key beam \(a key of kind = "beam", not of "toy"\)'):
        parse_config(TOY.replace("slope = 2.0", "slope = 2.0\nbeam = {}"))
    schema = json_schema()
    assert "ToyMachineConfig" in schema["$defs"] and "ToyModelConfig" in schema["$defs"]
    assert schema["$defs"]["ToyMachineConfig"]["properties"]["mass"]["unit"] == "kg"


def test_unregistered_kinds_are_refused_and_leave_the_schema():
    assert "toy" not in machine_kinds() and "toy-mass" not in model_kinds()
    with pytest.raises(
        ConfigError, match=r'machine\.kind must be one of "beam", "file-exchange", "wirebonder"; got \'toy\''
    ):
        parse_config(TOY)
    with pytest.raises(ConfigError, match="machine.kind must be one of"):
        machine_kind("toy")
    assert "ToyMachineConfig" not in json_schema()["$defs"]


def test_registering_checks_the_entry(toy):
    with pytest.raises(ValueError, match="registered already"):
        register_machine("toy", ToyMachineConfig, _toy_machine)
    with pytest.raises(TypeError, match="subclass of MachineConfig"):
        register_machine("other", ToyModelConfig, _toy_machine)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match='kind must default to "other"'):
        register_machine("other", ToyMachineConfig, _toy_machine)
    assert "other" not in machine_kinds()
