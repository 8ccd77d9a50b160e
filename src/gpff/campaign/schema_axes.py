"""The sections of a campaign file that say how many axes move: ``[reference]`` and ``[basis]``.

A campaign moves one axis or several at once. ``[reference]`` takes one number per
bound (one axis) or a list with one value per axis (docs/campaigns.md, 'Multi-axis
campaigns'); every axis starts at t = 0 with the same ``ts``, and an axis whose move is
shorter is held at its end, so every axis has the samples of the longest move plus
``settle_time``. ``[basis]`` lists plain derivative columns of one axis
(``derivatives``) or the columns of a block basis (eq. 37) as ``terms``, inline tables
mapping one to one to :class:`gpff.basis.Term`.
"""

from __future__ import annotations

import string
from typing import Annotated, Any, ClassVar, Literal

from pydantic import Field, PlainSerializer, PlainValidator, TypeAdapter, WithJsonSchema, model_validator

from gpff.basis._terms import NAMED_FUNCTIONS
from gpff.campaign.schema_base import (
    Integer,
    NonNegative,
    Positive,
    Section,
    Text,
    fail,
    in_range,
    key_field,
    number_list_schema,
)
from gpff.campaign.schema_limits import MAX_DERIVATIVE, MIN_DISTANCE, MIN_MOVE_SAMPLES

__all__ = [
    "AXIS_KEYS",
    "DEFAULT_AXIS_NAMES",
    "REFERENCE_KINDS",
    "BasisConfig",
    "FifthOrderReferenceConfig",
    "FourthOrderReferenceConfig",
    "ReferenceConfig",
    "TermConfig",
]

#: The keys of ``[reference]`` that take one number or one per axis.
AXIS_KEYS = ("distance", "vmax", "amax", "jmax", "smax", "cmax")
#: Default axis names of a multi-axis reference, in order (then ``a3``, ``a4`` … beyond them).
DEFAULT_AXIS_NAMES = ("x", "y", "z", "u", "v", "w")


def _per_axis(scalar: Any) -> PlainValidator:
    """The validator of a key taking one value of type ``scalar`` or a non-empty list of them (one per axis).

    One number stays a float (a single-axis file reads and writes as before); a
    list becomes a tuple, each entry checked like the number, its index in the message.
    """
    one = TypeAdapter(scalar)
    many = TypeAdapter(tuple[scalar, ...])

    def validate(value: Any) -> Any:
        if isinstance(value, (list, tuple)):
            if not value:
                fail((), "must be a number or a non-empty list with one value per axis, got []")
            return many.validate_python(tuple(value))
        return one.validate_python(value)

    return PlainValidator(validate)


_AS_LIST = PlainSerializer(lambda v: list(v) if isinstance(v, tuple) else v, when_used="json")
_PER_AXIS_SCHEMA = WithJsonSchema(number_list_schema({"type": "number", "exclusiveMinimum": 0}))
_DISTANCE = Annotated[
    Positive, in_range(MIN_DISTANCE, unit="m", why="a nanometre; the basis columns scale with the distance")
]
#: One number > 0 (one axis, or shared by all) or a non-empty list of them, one per axis.
PerAxis = Annotated[float | tuple[float, ...], _per_axis(Positive), _AS_LIST, _PER_AXIS_SCHEMA]
#: A distance (m, at least MIN_DISTANCE), or a list of them, one per axis.
PerAxisDistance = Annotated[float | tuple[float, ...], _per_axis(_DISTANCE), _AS_LIST, _PER_AXIS_SCHEMA]


def _axis_names(value: Any) -> tuple[str, ...]:
    if not isinstance(value, (list, tuple)) or not value:
        raise ValueError(f'must be a non-empty list of axis names, e.g. ["x", "y"], got {value!r}')
    for i, name in enumerate(value):
        if not (isinstance(name, str) and name and all(c in string.ascii_letters for c in name)):
            fail((i,), f"must be a name of ASCII letters (it names CSV columns, e.g. error_x), got {name!r}")
    if len(set(value)) != len(value):
        fail((), f"names an axis more than once: {list(value)}; give each axis its own name")
    return tuple(value)


AxisNames = Annotated[
    tuple[str, ...],
    PlainValidator(_axis_names),
    PlainSerializer(list, when_used="json"),
    WithJsonSchema({"type": "array", "items": {"type": "string", "pattern": "^[A-Za-z]+$"}, "minItems": 1}),
]


class ReferenceConfig(Section):
    """``[reference]``: the motion profile of every trial (make4-type fourth order, or fifth order), SI units.

    One axis: a number per bound. Several axes: a list with one value per axis
    (a number is shared by every axis); all axes start at t = 0 with the same
    ``ts``, a shorter move is held at its end.
    """

    path = "reference"
    kind: Text = key_field("fourth_order", "the profile's order")
    axes: AxisNames | None = key_field(
        None,
        'names of the axes (letters, e.g. ["x", "y"]); they name the signals\' columns in request and '
        "measurement files",
        default_text='one axis: none; several: "x", "y", "z", …',
    )
    distance: PerAxisDistance = key_field(
        ..., f"distance travelled, at least {MIN_DISTANCE:g} m; one, or one per axis", unit="m"
    )
    vmax: PerAxis = key_field(..., "velocity bound; one, or one per axis", unit="m/s")
    amax: PerAxis = key_field(..., "acceleration bound; one, or one per axis", unit="m/s²")
    jmax: PerAxis = key_field(..., "jerk bound; one, or one per axis", unit="m/s³")
    smax: PerAxis = key_field(..., "snap bound; one, or one per axis", unit="m/s⁴")
    ts: Positive = key_field(
        ...,
        f"sampling time of the machine; the move (at least distance/vmax long) must span {MIN_MOVE_SAMPLES} "
        "samples or more",
        unit="s",
    )
    settle_time: NonNegative = key_field(
        0.0, "time at rest after the motion, part of every trial (learned and scored)", unit="s"
    )

    #: The profile's order: its top derivative (snap: 4, crackle: 5) is piecewise constant.
    order: ClassVar[int] = 4

    def _axis_keys(self) -> tuple[str, ...]:
        return tuple(k for k in AXIS_KEYS if k in type(self).model_fields)

    @property
    def n_axes(self) -> int:
        """Number of axes that move (1 unless a bound is a list of several values or ``axes`` names several)."""
        lengths = [len(v) for k in self._axis_keys() if isinstance(v := getattr(self, k), tuple)]
        return max([*lengths, len(self.axes or ()), 1])

    def per_axis(self, key: str) -> tuple[float, ...]:
        """The value of ``key`` (e.g. ``"distance"``) for every axis, (n_axes,) in the key's unit."""
        value = getattr(self, key)
        return tuple(value) if isinstance(value, tuple) else (float(value),) * self.n_axes

    @property
    def axis_names(self) -> tuple[str, ...]:
        """The axes' names: ``axes`` as given, else x, y, z, … (one axis: ``("x",)``)."""
        if self.axes is not None:
            return self.axes
        n = self.n_axes
        return tuple(DEFAULT_AXIS_NAMES[a] if a < len(DEFAULT_AXIS_NAMES) else f"a{a}" for a in range(n))

    @property
    def longest_distance(self) -> float:
        """The largest distance of any axis, m."""
        return max(self.per_axis("distance"))

    def key(self, name: str, axis: int) -> str:
        """The key path of ``name`` for ``axis`` in messages: ``reference.distance`` or ``reference.distance[1]``."""
        return f"reference.{name}" + (f"[{axis}]" if isinstance(getattr(self, name), tuple) else "")

    @model_validator(mode="after")
    def _ts_small_against_the_move(self) -> ReferenceConfig:
        lists = [(k, len(v)) for k in self._axis_keys() if isinstance(v := getattr(self, k), tuple)]
        if self.axes is not None:
            first, n = "reference.axes names", len(self.axes)
        elif lists:
            first, n = f"reference.{lists[0][0]} has", lists[0][1]
        for k, length in lists:
            if length != n:
                fail(
                    (k,),
                    f"has {length} values, but {first} {n} (one per axis): give every list of [reference] one value "
                    "per axis, or one number shared by all axes",
                )
        for a, (distance, vmax) in enumerate(zip(self.per_axis("distance"), self.per_axis("vmax"))):
            shortest = distance / vmax  # s: no move is faster than at vmax throughout
            if self.ts > shortest / MIN_MOVE_SAMPLES:
                d, v = self.key("distance", a), self.key("vmax", a)
                fail(
                    ("ts",),
                    f"= {self.ts:g} s is not small against the move: it lasts at least {d} / "
                    f"{v} = {shortest:.6g} s, which must span at least {MIN_MOVE_SAMPLES} samples "
                    f"(ts <= {shortest / MIN_MOVE_SAMPLES:.6g} s); use the machine's sampling time",
                )
        return self


class FourthOrderReferenceConfig(ReferenceConfig):
    """``kind = "fourth_order"`` (the default): a fourth-order (make4-type) profile bounded up to snap."""

    kind: Literal["fourth_order"] = key_field("fourth_order", "a fourth-order profile (bounds up to snap)")

    @property
    def cmax(self) -> None:
        """A fourth-order profile has no crackle bound."""
        return None


class FifthOrderReferenceConfig(ReferenceConfig):
    """``kind = "fifth_order"``: a fifth-order profile, bounded up to crackle (``cmax``)."""

    kind: Literal["fifth_order"] = key_field("fifth_order", "a fifth-order profile (bounds up to crackle)")
    order: ClassVar[int] = 5
    cmax: PerAxis = key_field(..., "crackle bound; one, or one per axis", unit="m/s⁵")


REFERENCE_KINDS: dict[str, type[ReferenceConfig]] = {
    "fourth_order": FourthOrderReferenceConfig,
    "fifth_order": FifthOrderReferenceConfig,
}


def _function_name(value: Any) -> str:
    if not isinstance(value, str) or value not in NAMED_FUNCTIONS:
        raise ValueError(f"must be one of {', '.join(map(repr, NAMED_FUNCTIONS))} (named functions ψ), got {value!r}")
    return value


Order = Annotated[
    Integer,
    Field(ge=0),
    in_range(
        upper=MAX_DERIVATIVE,
        why="a profile's derivatives above its order, 4 or 5, are zero between its switching instants",
    ),
]


class TermConfig(Section):
    """One entry of ``basis.terms``: the column ψ(dⁿ r_source / dtⁿ) acting on force axis ``axis``."""

    path = "basis.terms"
    axis: Annotated[Integer, Field(ge=0)] = key_field(0, "the force axis the column acts on (0-based)")
    order: Order = key_field(..., "derivative order n of the reference, at most the profile's order")
    function: Annotated[str, PlainValidator(_function_name), WithJsonSchema({"enum": list(NAMED_FUNCTIONS)})] = (
        key_field("identity", f"ψ, one of {', '.join(NAMED_FUNCTIONS)}")
    )
    source_axis: Annotated[Integer, Field(ge=0)] | None = key_field(
        None, "the reference axis differentiated (0-based)", default_text="axis"
    )

    @property
    def source(self) -> int:
        """The reference axis differentiated."""
        return self.axis if self.source_axis is None else self.source_axis


class BasisConfig(Section):
    """``[basis]``: the feedforward basis Ψ: ``derivatives`` of one axis, or ``terms`` (the block basis, eq. 37).

    Exactly one of the two. ``derivatives = [2, 4]`` gives θ = [k_fa (kg), k_fs (kg s²)] on a
    single-axis reference; ``terms`` lists the columns of any number of axes in parameter order.
    """

    path = "basis"
    derivatives: (
        Annotated[
            tuple[Order, ...],
            Field(min_length=1),
        ]
        | None
    ) = key_field(
        None,
        "single axis: derivative orders of the reference, one parameter each, e.g. [2, 4]: θ = [k_fa (kg), "
        "k_fs (kg s²)]; at most the profile's order (4 for fourth_order, 5 for fifth_order)",
        default_text="none (give derivatives or terms)",
    )
    terms: Annotated[tuple[TermConfig, ...], Field(min_length=1)] | None = key_field(
        None,
        "any number of axes: the columns in parameter order, inline tables {axis, order, function, source_axis} "
        '(see "Multi-axis campaigns"), e.g. [{axis = 0, order = 2}, {axis = 1, order = 2}]',
        default_text="none (give derivatives or terms)",
    )
    time_shift: Literal["none", "half_sample"] = key_field(
        "none", '"half_sample" evaluates Ψ at t_k + ts/2 (undoes the zero-order-hold lag)'
    )

    @model_validator(mode="after")
    def _derivatives_or_terms(self) -> BasisConfig:
        if (self.derivatives is None) == (self.terms is None):
            fail(
                (),
                "needs exactly one of derivatives (one axis, e.g. derivatives = [2, 4]) and terms (inline tables "
                "{axis, order, …}, any number of axes)" + ("; remove one" if self.terms is not None else ""),
                table=True,
            )
        return self

    @property
    def columns(self) -> tuple[TermConfig, ...]:
        """The columns as terms (``derivatives`` become terms of axis 0)."""
        if self.terms is not None:
            return self.terms
        return tuple(TermConfig(order=n) for n in self.derivatives or ())

    @property
    def key_name(self) -> str:
        """The key that lists the columns: ``"derivatives"`` or ``"terms"``."""
        return "terms" if self.terms is not None else "derivatives"

    @property
    def n_parameters(self) -> int:
        """nθ, the number of columns."""
        return len(self.columns)

    def time_shift_s(self, ts: float) -> float:
        """The time shift in s for the sampling time ``ts`` (s)."""
        return ts / 2 if self.time_shift == "half_sample" else 0.0
