"""The sections of the wirebonder twin (docs/cs2.md): ``[machine] kind = "wirebonder"`` and ``[model] kind = "wirebonder"``.

The ``[machine.wirebonder]`` and ``[model.wirebonder]`` tables take the fields of
:class:`gpff.machines.wirebonder.WirebonderParams` (every one optional, its default the twin's),
except ``ts``, which is ``reference.ts``. Their keys, types and descriptions are made from the
dataclass and its docstring, so the configuration reference never drifts from the twin; the
values are validated by the dataclass itself (its messages name the field), reported as the key
of the table. :mod:`gpff.machines.registry` registers both kinds.
"""

from __future__ import annotations

import dataclasses
import re
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import StrictBool, create_model

from gpff.campaign.schema_base import ConfigError, Number, Section, fail, key_field
from gpff.machines.sections import MachineConfig, ModelConfig

if TYPE_CHECKING:  # pragma: no cover
    from gpff.machines.wirebonder import WirebonderParams

__all__ = ["WirebonderFields", "WirebonderMachineConfig", "WirebonderModelConfig"]


def _descriptions(doc: str) -> dict[str, str]:
    """Field name → first sentence of its entry in a numpydoc ``Parameters`` section."""
    out: dict[str, str] = {}
    section = doc.split("Parameters\n    ----------\n", 1)[-1]
    for names, text in re.findall(r"^    (\w[\w, ]*)\n((?:        .*\n?)+)", section, flags=re.MULTILINE):
        sentence = " ".join(text.split()).split(". ")[0].rstrip(".")
        for name in names.split(","):
            out[name.strip()] = sentence
    return out


def _fields_model() -> type[Section]:
    """A Section with one optional key per field of WirebonderParams (but ``ts``)."""
    from gpff.machines.wirebonder.params import WirebonderParams

    about = _descriptions(WirebonderParams.__doc__ or "")
    keys: dict[str, Any] = {}
    for f in dataclasses.fields(WirebonderParams):
        if f.name == "ts":
            continue
        kind: Any = tuple[Number, Number] if isinstance(f.default, tuple) else Number
        default = f.default if not isinstance(f.default, tuple) else tuple(f.default)
        keys[f.name] = (Annotated[kind, key_field(default, about.get(f.name, f.name))], default)
    model = create_model("WirebonderFields", __base__=Section, **keys)
    model.__doc__ = "The fields of :class:`gpff.machines.wirebonder.WirebonderParams` (defaults: the twin's)."
    model.path = "wirebonder"
    return model


WirebonderFields = _fields_model()


def wirebonder_params(fields: Section, ts: float, key: str) -> WirebonderParams:
    """The twin's parameters from a ``[<key>]`` table and ``reference.ts`` (ConfigError naming the table)."""
    from gpff.machines.wirebonder.params import WirebonderParams

    try:
        return WirebonderParams(**dict(fields), ts=ts)
    except (TypeError, ValueError) as exc:
        text = str(exc).replace("WirebonderParams.", f"{key}.").replace(f"{key}.ts", "reference.ts")
        if re.search(r"\bts\b", text) and "reference.ts" not in text:
            text += f" (ts is reference.ts = {ts:g} s)"
        raise ConfigError(f"[{key}]: {text}") from None


def _check_wirebonder(cfg: Any, fields: Section, key: str) -> None:
    """Two reference axes, a 2-D domain inside the strokes, parameters the twin accepts."""
    params = wirebonder_params(fields, cfg.reference.ts, key)
    axes = cfg.reference.n_axes
    if axes != 2:
        fail(
            (),
            f'the wirebonder ({key.split(".")[0]}.kind = "wirebonder") moves two axes, x and y, but [reference] '
            f"has {axes}; give reference.distance (and the bounds) one value per axis, e.g. distance = [1.9e-4, 4.3e-4]",
        )
    if cfg.domain.dim != 2:
        fail((), f"the wirebonder has 2-D positions (x, y), but the domain is {cfg.domain.dim}-D")
    half = (params.half_range_x, params.half_range_y)
    for axis, name in enumerate("xy"):
        lo, hi = cfg.domain.lower[axis], cfg.domain.upper[axis]
        if lo < -half[axis] or hi > half[axis]:
            fail(
                (),
                f"the domain's {name} range [{lo}, {hi}] m reaches beyond the wirebonder's {name} stroke "
                f"±{half[axis]} m ({key}.half_range_{name}); narrow domain.lower/upper",
            )


class WirebonderMachineConfig(MachineConfig):
    """``kind = "wirebonder"``: the CS2 twin (:class:`~gpff.machines.wirebonder.WirebonderTwin`).

    Each trial is simulated with the twin's force ripple, friction and y–z coupling, its
    measurement noise and trial-varying disturbance seeded by ``[campaign] seed``.
    """

    kind: Literal["wirebonder"] = key_field("wirebonder", "the simulated wirebonder of CS2")
    noise: StrictBool = key_field(True, "measurement noise and the trial-varying force disturbance (false: noise free)")
    wirebonder: WirebonderFields = key_field(  # type: ignore[valid-type]
        WirebonderFields(), "the twin's fields, a [machine.wirebonder] table (defaults: the CS2 twin)"
    )

    def check_campaign(self, cfg: Any) -> None:
        """Two axes, a 2-D domain inside the strokes, parameters the twin accepts."""
        _check_wirebonder(cfg, self.wirebonder, "machine.wirebonder")

    def describe(self) -> str:
        """One line for reports."""
        return "wirebonder (simulated CS2 twin, " + ("noise and disturbances)" if self.noise else "noise free)")


class WirebonderModelConfig(ModelConfig):
    """``kind = "wirebonder"``: the twin's nominal loop, pure masses at the nominal motor constants (SĜ)."""

    kind: Literal["wirebonder"] = key_field("wirebonder", "the wirebonder's nominal rigid-body loop")
    wirebonder: WirebonderFields = key_field(  # type: ignore[valid-type]
        WirebonderFields(), "the model's fields, a [model.wirebonder] table (defaults: the CS2 twin)"
    )

    def check_campaign(self, cfg: Any) -> None:
        """Two axes, a 2-D domain inside the strokes, parameters the twin accepts."""
        _check_wirebonder(cfg, self.wirebonder, "model.wirebonder")
