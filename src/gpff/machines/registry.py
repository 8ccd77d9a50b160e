"""Machine kinds and ILC-model kinds of a campaign: ``kind`` → a config section and a constructor.

A campaign file's ``[machine] kind`` names the machine that runs the trials and
``[model] kind`` the nominal closed loop whose SĜ filters the basis (the ILC
model). Each kind is one entry here: the pydantic section model of its table
(its keys, checked, documented in docs/campaigns.md) and the function that
builds it. A new simulated machine plugs in with one call::

    class ToyConfig(MachineConfig):
        kind: Literal["toy"] = "toy"
        mass: Positive = key_field(1.0, "moving mass", unit="kg")

    register_machine("toy", ToyConfig, lambda section, ctx: SimulatedMachine(...))

Built in: machines ``"beam"`` (the simulated flexible beam of CS1, docs/cs1.md),
``"wirebonder"`` (the simulated wirebonder of CS2) and ``"file-exchange"`` (a
real machine reached through request/measurement files); models ``"beam"`` (the
nominal beam at a position), ``"mass"`` (a rigid mass under a lead controller per axis)
and ``"wirebonder"`` (the twin's nominal rigid-body loop). Constructors import what they need when
they run, so reading a configuration stays cheap.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gpff.campaign.schema_base import ConfigError, Section
from gpff.machines.beam_sections import BeamFields, BeamMachineConfig, BeamModelConfig, beam_from_fields
from gpff.machines.exchange_sections import FileExchangeMachineConfig
from gpff.machines.sections import (
    CAMPAIGN_FILES,
    MAX_BANDWIDTH_FRACTION,
    MachineConfig,
    MassModelConfig,
    ModelConfig,
)
from gpff.machines.wirebonder_sections import (
    WirebonderMachineConfig,
    WirebonderModelConfig,
    wirebonder_params,
)

if TYPE_CHECKING:  # pragma: no cover
    from gpff.loop import ClosedLoop
    from gpff.machines.base import Machine

__all__ = [
    "CAMPAIGN_FILES",
    "MAX_BANDWIDTH_FRACTION",
    "BeamFields",
    "BeamMachineConfig",
    "BeamModelConfig",
    "FileExchangeMachineConfig",
    "MachineConfig",
    "MachineContext",
    "MachineKind",
    "MassModelConfig",
    "ModelConfig",
    "ModelKind",
    "beam_from_fields",
    "machine_kind",
    "machine_kinds",
    "model_kind",
    "model_kinds",
    "register_machine",
    "register_model",
    "unregister_machine",
    "unregister_model",
]


# -- the registry ------------------------------------------------------------------------------
@dataclass(frozen=True)
class MachineContext:
    """What a machine constructor gets besides its section.

    Attributes
    ----------
    config
        The whole campaign configuration (:class:`gpff.campaign.config.CampaignConfig`).
    directory
        The campaign directory.
    start_trial
        Trials already recorded (a simulated machine's noise resumes there).
    campaign_id
        The campaign's random id (None for a store without one).
    """

    config: Any
    directory: Path
    start_trial: int = 0
    campaign_id: str | None = None


@dataclass(frozen=True)
class MachineKind:
    """A machine kind: its ``[machine]`` section model and ``build(section, context) -> Machine``."""

    kind: str
    section: type[MachineConfig]
    build: Callable[[Any, MachineContext], Machine]


@dataclass(frozen=True)
class ModelKind:
    """An ILC-model kind: its ``[model]`` section model and ``build(section, ts) -> ClosedLoop`` (ts in s)."""

    kind: str
    section: type[ModelConfig]
    build: Callable[[Any, float], ClosedLoop]


_MACHINES: dict[str, MachineKind] = {}
_MODELS: dict[str, ModelKind] = {}


def _check_entry(kind: str, section: type[Section], base: type[Section], table: dict[str, Any]) -> None:
    if not (isinstance(kind, str) and kind):
        raise ValueError(f"a kind must be a non-empty string, got {kind!r}")
    if kind in table:
        raise ValueError(f"kind {kind!r} is registered already; unregister it first")
    if not (isinstance(section, type) and issubclass(section, base)):
        raise TypeError(f"the section of kind {kind!r} must be a subclass of {base.__name__}, got {section!r}")
    default = section.model_fields["kind"].default
    if default != kind:
        raise ValueError(
            f'{section.__name__}.kind must default to "{kind}" (declare kind: Literal["{kind}"] = "{kind}")'
        )


def register_machine(
    kind: str, section: type[MachineConfig], build: Callable[[Any, MachineContext], Machine]
) -> MachineKind:
    """Add a machine kind: ``[machine] kind = "<kind>"`` is validated by ``section`` and built by ``build``.

    Parameters
    ----------
    kind
        The name in the file.
    section
        A :class:`MachineConfig` subclass with ``kind: Literal["<kind>"] = "<kind>"``.
    build
        ``build(section, context) -> Machine`` (see :class:`MachineContext`).
    """
    _check_entry(kind, section, MachineConfig, _MACHINES)
    _MACHINES[kind] = entry = MachineKind(kind, section, build)
    return entry


def register_model(kind: str, section: type[ModelConfig], build: Callable[[Any, float], ClosedLoop]) -> ModelKind:
    """Add an ILC-model kind: ``[model] kind = "<kind>"``; ``build(section, ts) -> ClosedLoop``."""
    _check_entry(kind, section, ModelConfig, _MODELS)
    _MODELS[kind] = entry = ModelKind(kind, section, build)
    return entry


def unregister_machine(kind: str) -> None:
    """Remove a machine kind (e.g. one a test registered)."""
    _MACHINES.pop(kind, None)


def unregister_model(kind: str) -> None:
    """Remove an ILC-model kind."""
    _MODELS.pop(kind, None)


def machine_kinds() -> dict[str, MachineKind]:
    """The machine kinds, in the order registered."""
    return dict(_MACHINES)


def model_kinds() -> dict[str, ModelKind]:
    """The ILC-model kinds, in the order registered."""
    return dict(_MODELS)


def machine_kind(kind: str) -> MachineKind:
    """The entry of a machine kind; ConfigError naming the known kinds if there is none."""
    if kind not in _MACHINES:
        raise ConfigError(f"machine.kind must be one of {', '.join(map(repr, _MACHINES))}; got {kind!r}")
    return _MACHINES[kind]


def model_kind(kind: str) -> ModelKind:
    """The entry of an ILC-model kind."""
    if kind not in _MODELS:
        raise ConfigError(f"model.kind must be one of {', '.join(map(repr, _MODELS))}; got {kind!r}")
    return _MODELS[kind]


# -- the built-in constructors -------------------------------------------------------------------
def _beam_machine(section: BeamMachineConfig, ctx: MachineContext) -> Machine:
    from gpff.loop import ClosedLoop
    from gpff.machines.simulated import SimulatedMachine

    cfg = ctx.config
    ts = cfg.reference.ts
    beam = section.beam.build("machine.beam")

    def loop_at(p: Any) -> ClosedLoop:  # p: a position (1,), m
        return _loop(lambda: ClosedLoop(beam.plant(p), beam.controller(), ts=ts), "machine.beam", ts)

    return SimulatedMachine(
        loop_at,
        noise_std=section.noise_std,
        seed=cfg.seed,
        lower=cfg.domain.lower,
        upper=cfg.domain.upper,
        start_trial=ctx.start_trial,
    )


def _file_exchange_machine(section: FileExchangeMachineConfig, ctx: MachineContext) -> Machine:
    from gpff.machines.file_exchange import FileExchangeMachine

    reference = ctx.config.reference
    return FileExchangeMachine(
        ctx.directory / section.outbox,
        ctx.directory / section.inbox,
        ctx.config.reference.ts,
        fmt=section.format,
        start_trial=ctx.start_trial,
        error_unit=section.error_unit,
        campaign_id=ctx.campaign_id,
        axes=reference.axis_names if reference.n_axes > 1 else None,
    )


def _wirebonder_machine(section: WirebonderMachineConfig, ctx: MachineContext) -> Machine:
    from gpff.machines.wirebonder import WirebonderTwin

    params = wirebonder_params(section.wirebonder, ctx.config.reference.ts, "machine.wirebonder")
    return WirebonderTwin(params, seed=ctx.config.seed, noise=section.noise, start_trial=ctx.start_trial)


def _wirebonder_model(section: WirebonderModelConfig, ts: float) -> ClosedLoop:
    from gpff.machines.wirebonder import nominal_loop

    params = wirebonder_params(section.wirebonder, ts, "model.wirebonder")
    return _loop(lambda: nominal_loop(params), "model.wirebonder", ts)


def _beam_model(section: BeamModelConfig, ts: float) -> ClosedLoop:
    import numpy as np

    from gpff.loop import ClosedLoop

    beam = section.beam.build("model.beam")
    position: Any = np.asarray(section.position)
    try:
        plant = beam.plant(position)
    except ValueError as exc:
        raise ConfigError(f"model.position = {list(section.position)}: {exc}") from None
    return _loop(lambda: ClosedLoop(plant, beam.controller(), ts=ts), "model.beam", ts)


def _mass_model(section: MassModelConfig, ts: float) -> ClosedLoop:
    import control

    from gpff.controllers import lead_controller
    from gpff.loop import ClosedLoop

    masses, bandwidths = section.per_axis("mass", section.n_axes), section.per_axis("bandwidth_hz", section.n_axes)
    if len(masses) == 1:
        plant = control.ss(control.tf([1.0], [masses[0], 0.0, 0.0]))
        controller = lead_controller(masses[0], bandwidths[0])
    else:  # decentralised: one rigid mass and one lead controller per axis, a diagonal MIMO loop
        plant = control.append(*(control.ss(control.tf([1.0], [m, 0.0, 0.0])) for m in masses))
        controller = control.append(*(lead_controller(m, fc) for m, fc in zip(masses, bandwidths)))
    return _loop(lambda: ClosedLoop(plant, controller, ts=ts), "model", ts)


def _loop(build: Callable[[], ClosedLoop], table: str, ts: float) -> ClosedLoop:
    """``build()``, an unstable loop refused as a ConfigError naming the ``table``'s bandwidth and reference.ts."""
    try:
        return build()
    except ValueError as exc:
        if "unstable" not in str(exc):
            raise
        raise ConfigError(
            f"{table}.bandwidth_hz: the feedback loop of [{table}] at reference.ts = {ts:g} s is unstable; lower "
            f"{table}.bandwidth_hz (for a beam, its flexible modes also limit it: check damping and lead_ratio). "
            f"{exc}"
        ) from None


register_machine("beam", BeamMachineConfig, _beam_machine)
register_machine("file-exchange", FileExchangeMachineConfig, _file_exchange_machine)
register_machine("wirebonder", WirebonderMachineConfig, _wirebonder_machine)
register_model("beam", BeamModelConfig, _beam_model)
register_model("mass", MassModelConfig, _mass_model)
register_model("wirebonder", WirebonderModelConfig, _wirebonder_model)
