"""The sections of the simulated flexible beam (docs/cs1.md): ``[machine] kind = "beam"`` and ``[model] kind = "beam"``.

:mod:`gpff.machines.registry` registers them and re-exports every public name here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Field, ValidationError, WithJsonSchema

from gpff.campaign.schema_base import (
    ConfigError,
    Integer,
    NonNegative,
    Number,
    Positive,
    Section,
    Vector,
    describe,
    fail,
    key_field,
    number_list_schema,
    one_or_list,
)
from gpff.machines.sections import MachineConfig, ModelConfig, _check_bandwidth

if TYPE_CHECKING:  # pragma: no cover
    from gpff.machines.beam import FlexibleBeam

__all__ = ["BeamFields", "BeamMachineConfig", "BeamModelConfig", "beam_from_fields"]


# -- the flexible beam ---------------------------------------------------------------------------
Damping = Annotated[Number, Field(ge=0, lt=1)]
DampingList = Annotated[
    tuple[Damping, ...],
    Field(min_length=1),
    one_or_list,
    WithJsonSchema(number_list_schema({"type": "number", "minimum": 0, "exclusiveMaximum": 1})),
]


class BeamFields(Section):
    """The fields of :class:`gpff.machines.beam.FlexibleBeam` (a free-free steel beam, docs/cs1.md).

    Defaults are the beam's own (the CS1 beam: 0.5 m x 40 mm x 1 mm steel, 0.157 kg).
    """

    path = "beam"
    youngs_modulus: Positive = key_field(210e9, "Young's modulus E", unit="Pa")
    density: Positive = key_field(7850.0, "density ρ", unit="kg/m³")
    length: Positive = key_field(0.5, "length L; positions run from -L/2 to L/2 about the centre", unit="m")
    width: Positive = key_field(0.04, "width w", unit="m")
    thickness: Positive = key_field(0.001, "thickness t (bending about the thin axis)", unit="m")
    damping: DampingList = key_field(
        (0.2, 0.06),
        "modal damping ratios ζ in [0, 1) of the first, second, ... symmetric flexible modes "
        "(later modes take the last value); one number or a list",
    )
    n_modes: Annotated[Integer, Field(ge=1)] = key_field(6, "flexible modes modelled (symmetric and antisymmetric)")
    bandwidth_hz: Positive = key_field(
        4.0, "feedback crossover frequency, tuned on the rigid mass; at most 0.1/reference.ts", unit="Hz"
    )
    lead_ratio: Annotated[Number, Field(gt=1)] = key_field(3.0, "lead ratio of the feedback filter, > 1")

    def build(self, key: str = "beam") -> FlexibleBeam:
        """The :class:`~gpff.machines.beam.FlexibleBeam`; ``key`` names the table in messages."""
        from gpff.machines.beam import FlexibleBeam

        try:
            return FlexibleBeam(**dict(self))
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"[{key}]: {exc}") from None


def beam_from_fields(fields: BeamFields | dict[str, Any], key: str) -> FlexibleBeam:
    """A FlexibleBeam from a :class:`BeamFields` table or a dict of its fields (``key`` names the table)."""
    if isinstance(fields, BeamFields):
        return fields.build(key)
    try:
        beam: BeamFields = BeamFields.__pydantic_validator__.validate_python(fields)
    except ValidationError as exc:
        raise ConfigError(describe(exc, key)) from None
    return beam.build(key)


def _check_beam_domain(cfg: Any, beam: BeamFields, key: str) -> None:
    n_axes = getattr(cfg.reference, "n_axes", 1)
    if n_axes != 1:
        fail(
            (),
            f'the beam ({key} = "beam") moves one axis, but the reference has {n_axes}; give [reference] one '
            "number per bound (or choose a multi-axis machine and model)",
        )
    dim = cfg.domain.dim
    if dim != 1:
        fail(
            (),
            f'the beam ({key} = "beam") has 1-D positions, but the domain is {dim}-D; '
            "use one entry in domain.lower/upper/step",
        )
    half = beam.length / 2
    lo, hi = cfg.domain.lower[0], cfg.domain.upper[0]
    if lo < -half or hi > half:
        table = key.split(".")[0]
        fail(
            (),
            f'the domain [{lo}, {hi}] m reaches beyond the beam ({key} = "beam"), whose positions run '
            f"from -L/2 to L/2 = [{-half}, {half}] m (L = {table}.beam.length); narrow domain.lower/upper",
        )


# -- built-in machines ---------------------------------------------------------------------------
class BeamMachineConfig(MachineConfig):
    """``kind = "beam"``: the simulated flexible beam (:class:`~gpff.machines.beam.FlexibleBeam`).

    Each trial is simulated in closed loop at the position, with seeded white
    measurement noise (``[campaign] seed``).
    """

    kind: Literal["beam"] = key_field("beam", "a simulated flexible beam")
    noise_std: NonNegative = key_field(
        0.0, "standard deviation of the white measurement noise, at most reference.distance", unit="m"
    )
    beam: BeamFields = key_field(BeamFields(), "the beam's fields, a [machine.beam] table (defaults: the CS1 beam)")

    def check_campaign(self, cfg: Any) -> None:
        """1-D positions, inside the beam; a bandwidth below the sampling rate; noise below the move."""
        _check_beam_domain(cfg, self.beam, "machine.kind")
        _check_bandwidth(self.beam.bandwidth_hz, "machine.beam.bandwidth_hz", cfg)
        distance = cfg.reference.distance
        if self.noise_std > distance:
            fail(
                ("machine", "noise_std"),
                f"= {self.noise_std:g} m is larger than the move, reference.distance = {distance:g} m: the "
                "simulated errors would be noise alone (and beyond about 1e150 m their squares overflow); "
                f"use a noise_std of at most {distance:g} m",
            )

    def describe(self) -> str:
        """One line for reports: the kind and what it is."""
        return f"beam (simulated flexible beam, measurement noise σ = {self.noise_std:.3g} m)"


# -- built-in ILC models ---------------------------------------------------------------------------
class BeamModelConfig(ModelConfig):
    """``kind = "beam"``: the nominal flexible beam at ``position``, under the beam's own feedback."""

    kind: Literal["beam"] = key_field("beam", "the nominal beam at one position")
    position: Vector = key_field((0.0,), "where the model beam is evaluated (one entry per position axis)", unit="m")
    beam: BeamFields = key_field(BeamFields(), "the model beam's fields, a [model.beam] table (defaults: the CS1 beam)")

    def check_campaign(self, cfg: Any) -> None:
        """1-D positions, inside the beam; one coordinate in position."""
        _check_beam_domain(cfg, self.beam, "model.kind")
        _check_bandwidth(self.beam.bandwidth_hz, "model.beam.bandwidth_hz", cfg)
        if len(self.position) != cfg.domain.dim:
            fail(
                ("model", "position"),
                f"must have {cfg.domain.dim} entry (one per position axis), got {list(self.position)}",
            )
