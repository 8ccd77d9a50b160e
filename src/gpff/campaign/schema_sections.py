"""The sections of a campaign file that do not depend on a registry: one frozen pydantic model each.

The reference and basis sections (one axis or several) live in :mod:`gpff.campaign.schema_axes`
and are re-exported here; the machine and ILC-model sections live with their kinds in
:mod:`gpff.machines.registry`; the whole file is
:class:`gpff.campaign.schema.CampaignConfig` (docs/campaigns.md).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BeforeValidator,
    Field,
    PlainSerializer,
    PlainValidator,
    StrictBool,
    ValidationInfo,
    WithJsonSchema,
    model_validator,
)

from gpff.campaign.schema_axes import (
    REFERENCE_KINDS,
    BasisConfig,
    FifthOrderReferenceConfig,
    FourthOrderReferenceConfig,
    ReferenceConfig,
    TermConfig,
)
from gpff.campaign.schema_base import (
    Integer,
    NonNegative,
    Number,
    Positive,
    PositiveVector,
    Section,
    Vector,
    fail,
    in_range,
    key_field,
    number_list_schema,
)
from gpff.campaign.schema_limits import (
    DESIGN_MATRICES,
    MAX_CANDIDATES,
    MAX_DERIVATIVE,
    MAX_KERNEL_DEPTH,
    MAX_RESTARTS,
    MAX_WEIGHT,
    MIN_DISTANCE,
    MIN_MOVE_SAMPLES,
    MIN_WEIGHT,
    _grid_size,
    check_grid_size,
    design_memory_gb,
    grid_axis,
    grid_counts,
)

__all__ = [
    "DESIGN_MATRICES",
    "MAX_CANDIDATES",
    "MAX_DERIVATIVE",
    "MAX_KERNEL_DEPTH",
    "MAX_RESTARTS",
    "MAX_WEIGHT",
    "MIN_DISTANCE",
    "MIN_MOVE_SAMPLES",
    "MIN_WEIGHT",
    "REFERENCE_KINDS",
    "BasisConfig",
    "CampaignSection",
    "DesignConfig",
    "DomainConfig",
    "FifthOrderReferenceConfig",
    "FourthOrderReferenceConfig",
    "GPConfig",
    "ILCConfig",
    "ReferenceConfig",
    "StopConfig",
    "TermConfig",
    "check_grid_size",
    "design_memory_gb",
    "grid_axis",
    "grid_counts",
]


# -- value types of several sections ---------------------------------------------------------------
def _points(value: Any) -> Any:
    """A list of positions; a bare number is a 1-D position."""
    if isinstance(value, (list, tuple)):
        return [[v] if isinstance(v, (int, float)) and not isinstance(v, bool) else v for v in value]
    return value


Points = Annotated[
    tuple[tuple[Number, ...], ...],
    BeforeValidator(_points),
    WithJsonSchema({"type": "array", "items": number_list_schema({"type": "number"})}),
]


# -- the sections ------------------------------------------------------------------------------
class CampaignSection(Section):
    """``[campaign]`` (optional): settings of the campaign as a whole."""

    path = "campaign"
    seed: Annotated[Integer, Field(ge=0)] = key_field(
        0, "seeds the simulated measurement noise and the restarts of the GP hyperparameter fits"
    )


class ILCConfig(Section):
    """``[ilc]``: trials per position, which of them become GP data, the weights and the update law.

    ``update = "model"``: the ILCBF step with the position-independent model SĜ;
    ``"data_driven"``: the step with the secant estimate of the true SGΨ from the
    position's own trials, which removes the model's fixed-point bias.
    """

    path = "ilc"
    trials: Annotated[Integer, Field(ge=1)] = key_field(..., "trials per position")
    data_trials: tuple[Integer, Integer] | None = key_field(
        None,
        "[first, last] trial (1-based, inclusive) whose θ become GP data",
        default_text="[trials, trials]",
    )
    we: Annotated[
        Positive, in_range(MIN_WEIGHT, MAX_WEIGHT, why="the ILC update squares √W_e J; it must stay inside doubles")
    ] = key_field(1.0, f"error weight W_e, in [{MIN_WEIGHT:g}, {MAX_WEIGHT:g}]")
    wf: Annotated[
        NonNegative, in_range(upper=MAX_WEIGHT, why="the ILC update squares √W_f Ψ; it must stay inside doubles")
    ] = key_field(0.0, f"feedforward weight W_f (robustness against model mismatch), at most {MAX_WEIGHT:g}")
    update: Literal["model", "data_driven"] = key_field("model", "the update law")
    probe: Annotated[Number, Field(ge=0, le=1)] = key_field(
        0.05, 'update = "data_driven": size of the excitation step that makes SGΨ observable, relative to θ\'s step'
    )

    @model_validator(mode="after")
    def _data_trials_within_trials(self) -> ILCConfig:
        if self.data_trials is not None:
            first, last = self.data_trials
            if not 1 <= first <= last <= self.trials:
                fail(
                    ("data_trials",),
                    f"must satisfy 1 <= first <= last <= ilc.trials = {self.trials}, got {list(self.data_trials)}",
                )
        return self

    @property
    def data_first(self) -> int:
        """First trial (1-based) whose θ becomes GP data."""
        return self.data_trials[0] if self.data_trials is not None else self.trials

    @property
    def data_last(self) -> int:
        """Last trial (1-based, inclusive) whose θ becomes GP data."""
        return self.data_trials[1] if self.data_trials is not None else self.trials


class DomainConfig(Section):
    """``[domain]``: the operating range and the candidate grid ``lower + k·step`` up to ``upper``.

    At most 12000 candidates n̄ in all: the MI design needs about 4 x 8 x n̄² bytes (4.6 GB at 12000).
    """

    path = "domain"
    lower: Vector = key_field(..., "lower corner, one entry per position axis", unit="m")
    upper: Vector = key_field(..., "upper corner", unit="m")
    step: PositiveVector = key_field(..., "candidate grid spacing per axis", unit="m")

    @model_validator(mode="after")
    def _a_grid(self) -> DomainConfig:
        d = len(self.lower)
        for name in ("upper", "step"):
            n = len(getattr(self, name))
            if n != d:
                fail((name,), f"must have {d} entries (one per position axis, like domain.lower), got {n}")
        for i, (lo, hi) in enumerate(zip(self.lower, self.upper)):
            if lo > hi:
                fail(("lower", i), f"= {lo} is above domain.upper[{i}] = {hi}")
        try:
            _grid_size(self)
        except ValueError as exc:
            fail(("step",), str(exc))
        return self

    @property
    def dim(self) -> int:
        """Number of position coordinates d."""
        return len(self.lower)


def _kernel_depth(spec: Any) -> int:
    """How deep kernel tables nest in ``spec`` (a table alone: 1), counted without recursion."""
    deepest, stack = 0, [(spec, 1)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, dict):
            deepest = max(deepest, depth)
            if deepest > MAX_KERNEL_DEPTH:
                break
            stack.extend((v, depth + 1) for v in value.values())
        elif isinstance(value, (list, tuple)):
            stack.extend((v, depth) for v in value)
    return deepest


def _kernel_spec(spec: Any, info: ValidationInfo) -> dict[str, Any]:
    if _kernel_depth(spec) > MAX_KERNEL_DEPTH:
        raise ValueError(
            f"nests kernel tables (base, terms) more than {MAX_KERNEL_DEPTH} deep; a campaign kernel nests at "
            f"most {MAX_KERNEL_DEPTH} (e.g. a sum of products of reflective kernels is 4)"
        )
    spec = _lists(spec)
    if not (info.context or {}).get("defer_kernels"):
        from gpff.campaign.kernel_spec import build_kernel

        build_kernel(spec)  # ValueError: the message names the kernel key
    return dict(spec)


def _lists(value: Any) -> Any:
    """Tuples to lists, deeply (a kernel table as TOML gives it back)."""
    if isinstance(value, dict):
        return {k: _lists(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_lists(v) for v in value]
    return value


def _one_or_tables(value: Any) -> Any:
    if isinstance(value, dict):
        return [value]
    if isinstance(value, (list, tuple)) and all(isinstance(v, dict) for v in value) and value:
        return value
    raise ValueError(f"must be one kernel table or a list of them, one per basis column; got {value!r}")


_KERNEL_SCHEMA = {
    "type": "object",
    "required": ["type"],
    "properties": {"type": {"type": "string"}},
    "description": "a kernel table (see 'Kernel tables')",
}
KernelSpec = Annotated[dict[str, Any], AfterValidator(_kernel_spec)]


Mean = Literal["zero", "constant"] | float


def _mean_value(value: Any) -> Mean:
    if value == "zero" or value == "constant":
        return "zero" if value == "zero" else "constant"
    if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    raise ValueError(f'must be "zero", "constant" or a finite number (a fixed prior mean), got {value!r}')


def _mean(value: Any) -> Mean | tuple[Mean, ...]:
    if not isinstance(value, (list, tuple)):
        return _mean_value(value)
    if not value:
        raise ValueError("must be one mean or a list of them, one per parameter; got []")
    out = []
    for i, v in enumerate(value):
        try:
            out.append(_mean_value(v))
        except ValueError as exc:
            fail((i,), str(exc), v)
    return tuple(out)


_MEAN_ITEM = {"anyOf": [{"enum": ["zero", "constant"]}, {"type": "number"}]}
MeanSpec = Annotated[
    Mean | tuple[Mean, ...],
    PlainValidator(_mean),
    PlainSerializer(lambda v: list(v) if isinstance(v, tuple) else v, when_used="json"),
    WithJsonSchema({"anyOf": [*_MEAN_ITEM["anyOf"], {"type": "array", "items": _MEAN_ITEM, "minItems": 1}]}),
]


class GPConfig(Section):
    """``[gp]``: one Gaussian process per parameter: kernels, noise, mean and hyperparameter fitting.

    ``kernels``, ``noise_variance`` and ``mean`` take one value for every parameter or a list with
    one per basis column.
    """

    path = "gp"
    kernels: Annotated[
        tuple[KernelSpec, ...],
        BeforeValidator(_one_or_tables),
        WithJsonSchema({"anyOf": [_KERNEL_SCHEMA, {"type": "array", "items": _KERNEL_SCHEMA, "minItems": 1}]}),
    ] = key_field(..., "kernel table(s): one for every parameter, or one per basis column")
    noise_variance: PositiveVector = key_field(
        ..., "variance of the estimates' noise, initial (or fixed) value; one, or one per parameter", unit="unit²"
    )
    optimize: StrictBool = key_field(True, "fit the hyperparameters by marginal likelihood ...")
    min_positions_to_fit: Annotated[Integer, Field(ge=1)] = key_field(
        3, "... once this many distinct positions have data (before: the kernels as given)"
    )
    n_restarts: Annotated[
        Integer,
        Field(ge=0),
        in_range(upper=MAX_RESTARTS, why="each restart is a full fit of every parameter GP, after every position"),
    ] = key_field(3, f"random restarts of each hyperparameter fit, at most {MAX_RESTARTS}")
    mean: MeanSpec = key_field(
        "zero",
        'prior mean: "zero", "constant" (estimated with the hyperparameters) or a number (fixed, in the '
        "parameter's unit); one, or one per parameter",
    )


class DesignConfig(Section):
    """``[design]``: where to learn: listed positions, an a-priori MI design or a sequential one.

    ``"positions"`` learns at ``positions`` in order; ``"a_priori_mi"`` plans every
    position before the first trial (with the GP hyperparameters as given);
    ``"sequential_mi"`` picks each next position on the GPs fitted so far.
    """

    path = "design"
    strategy: Literal["positions", "a_priori_mi", "sequential_mi"] = key_field(..., "how positions are chosen")
    positions: Points = key_field(
        (), 'strategy = "positions" only (and required there): the positions to learn at, in order', unit="m"
    )
    initial: Points = key_field(
        (),
        "MI strategies: the first position(s), before the design takes over (on the grid for a_priori_mi); "
        'not used by strategy = "positions"',
        unit="m",
    )
    parameters: Annotated[tuple[Annotated[Integer, Field(ge=0)], ...], Field(min_length=1)] = key_field(
        (0,), "the parameter GP(s) whose information drives the design (0-based basis columns)"
    )

    @model_validator(mode="after")
    def _positions_for_their_strategy(self) -> DesignConfig:
        if self.strategy == "positions" and not self.positions:
            fail(("positions",), 'must list the positions for strategy = "positions"')
        if self.strategy != "positions" and self.positions:
            fail(
                ("positions",),
                f'applies to strategy = "positions" only, not {self.strategy!r}; remove it (or list the '
                "first positions of an MI design in design.initial)",
            )
        if len(set(self.parameters)) != len(self.parameters):
            fail(("parameters",), f"lists a parameter more than once: {list(self.parameters)}; name each index once")
        return self


class StopConfig(Section):
    """``[stop]``: when the campaign ends: after ``n_positions``, or earlier by ``std_tolerance`` or ``min_gain``."""

    path = "stop"
    n_positions: Annotated[Integer, Field(ge=1)] = key_field(..., "stop after this many positions")
    std_tolerance: Positive | None = key_field(
        None,
        "stop when the posterior std of the design GP(s) is below this everywhere on the grid (parameter unit)",
        default_text="none",
    )
    min_gain: Positive | None = key_field(
        None,
        "MI designs: stop when the information gain ½ ln δ of the next pick is below this",
        unit="nats",
        default_text="none",
    )
