"""The campaign configuration: a whole campaign file as one frozen pydantic model (docs/campaigns.md).

:class:`CampaignConfig` holds one section model per table of the file. Every
key is checked where it is read, every key that does not apply to the chosen
``kind`` is refused, and the rules that join several tables are checked once
all of them are valid. A problem raises :class:`~gpff.campaign.config.ConfigError`
naming the key path.

Build one in Python with :meth:`CampaignConfig.model_validate` (a dict shaped
like the file) or from the section models by keyword; :meth:`CampaignConfig.to_toml`
writes the TOML record the campaign store keeps, and
``parse_config(cfg.to_toml()) == cfg``.

The reference docs/campaigns.md and the JSON Schema docs/campaign.schema.json
(for editors: completion and checks while writing a campaign file) are
generated from these models::

    python -m gpff.campaign.schema --write-docs     # regenerate both
    python -m gpff.campaign.schema --check-docs     # exit 1 if either is stale
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Annotated, Any

from pydantic import PrivateAttr, ValidationInfo, model_validator

from gpff.campaign.schema_base import TOP_LEVEL_TABLES, KindOf, Section, dumps_toml, fail, key_field
from gpff.campaign.schema_sections import (
    REFERENCE_KINDS,
    BasisConfig,
    CampaignSection,
    DesignConfig,
    DomainConfig,
    GPConfig,
    ILCConfig,
    ReferenceConfig,
    StopConfig,
)
from gpff.machines.registry import MachineConfig, ModelConfig, machine_kinds, model_kinds

__all__ = ["DOCS", "CampaignConfig", "generated_docs", "json_schema", "main"]

#: Where the generated reference lives (the repository's docs/ folder).
DOCS = Path(__file__).resolve().parents[3] / "docs"


def _machine_sections() -> dict[str, type[Section]]:
    return {kind: entry.section for kind, entry in machine_kinds().items()}


def _model_sections() -> dict[str, type[Section]]:
    return {kind: entry.section for kind, entry in model_kinds().items()}


def _reference_sections() -> dict[str, type[Section]]:
    return dict(REFERENCE_KINDS)


class CampaignConfig(Section):
    """A whole campaign configuration, one table per section (docs/campaigns.md).

    Besides each key's own checks, the tables must agree: a beam machine or
    model needs a 1-D domain inside the beam; ``gp.kernels``,
    ``gp.noise_variance`` and ``gp.mean`` give one value or one per basis
    column; reflective and folded kernels mirror about a point inside the
    domain, on its axes; the basis columns' derivative orders are at most the
    reference's order and their axes below its number of axes
    (``basis.derivatives`` for one axis only); bandwidths lie below a tenth of
    the sampling frequency and the simulated noise below the move's distance; ``design.parameters`` name basis columns;
    ``design.positions`` and ``design.initial`` lie in the domain, with one
    coordinate per axis; ``design.initial`` lists no position twice and no more
    than ``stop.n_positions``; ``stop.min_gain`` needs an MI design.
    """

    path = ""
    campaign: CampaignSection = key_field(CampaignSection(), "the [campaign] table (optional)")
    machine: Annotated[MachineConfig, KindOf("machine", _machine_sections)] = key_field(
        ..., "the machine that runs the trials"
    )
    reference: Annotated[ReferenceConfig, KindOf("reference", _reference_sections, "fourth_order")] = key_field(
        ..., "the motion profile of every trial"
    )
    basis: BasisConfig = key_field(..., "the feedforward basis")
    model: Annotated[ModelConfig, KindOf("model", _model_sections)] = key_field(..., "the ILC model SĜ")
    ilc: ILCConfig = key_field(..., "trials per position and the ILC update")
    domain: DomainConfig = key_field(..., "operating range and candidate grid")
    gp: GPConfig = key_field(..., "the parameter GPs")
    design: DesignConfig = key_field(..., "where to learn")
    stop: StopConfig = key_field(..., "when to stop")
    _text: str | None = PrivateAttr(default=None)

    @classmethod
    def check_table(cls, value: Any, hint: Callable[[str], str] | None = None) -> None:
        """Refuse anything but a table of the known sections."""
        if isinstance(value, cls):
            return
        if not isinstance(value, Mapping):
            fail((), f"a campaign configuration must be a table of sections, got {value!r}")
        unknown = sorted(set(value) - set(cls.known_keys()))
        if unknown:
            fail(
                (),
                f"unknown section(s) {', '.join(f'[{k}]' for k in unknown)}; "
                f"a campaign configuration has {', '.join(f'[{k}]' for k in TOP_LEVEL_TABLES)}",
            )

    @model_validator(mode="after")
    def _tables_agree(self, info: ValidationInfo) -> CampaignConfig:
        self._check_basis()
        self.machine.check_campaign(self)
        self.model.check_campaign(self)
        self._check_gp(kernels=not (info.context or {}).get("defer_kernels"))
        self._check_design()
        return self

    def _check_basis(self) -> None:
        order, ref, basis = self.reference.order, self.reference, self.basis
        n_axes = ref.n_axes
        if basis.derivatives is not None and n_axes > 1:
            fail(
                ("basis", "derivatives"),
                f"is for a single-axis reference, but the reference has {n_axes} axes; list the columns of every "
                "axis as basis.terms, e.g. terms = [{axis = 0, order = 2}, {axis = 1, order = 2}]",
            )
        for i, term in enumerate(basis.columns):
            where: tuple[str | int, ...] = ("basis", "derivatives", i) if basis.terms is None else ("basis", "terms", i)
            if term.order > order:
                fail(
                    where if basis.terms is None else (*where, "order"),
                    f"= {term.order} is above the order of the reference (reference.kind = {ref.kind!r}: {order}); "
                    f"its derivatives above the {order}th are zero between the switching instants and hold only "
                    f"impulses when sampled, so their θ cannot be learned; use orders 0..{order}",
                )
            for key, axis in (("axis", term.axis), ("source_axis", term.source_axis)):
                if axis is not None and axis >= n_axes:
                    fail(
                        (*where, key),
                        f"= {axis} is not an axis of the reference, which has {n_axes} (axes 0..{n_axes - 1}: "
                        f"{', '.join(ref.axis_names)}); give one value per axis in [reference] or use an axis "
                        f"index below {n_axes}",
                    )

    def _check_gp(self, kernels: bool = True) -> None:
        """The [gp] lists agree with the basis; with ``kernels``, the kernels' axes and centres with the domain."""
        n = self.basis.n_parameters
        gp = self.gp
        if len(gp.kernels) not in (1, n):
            fail(
                ("gp", "kernels"),
                f"must be one kernel table or a list of {n} (one per basis column), got {len(gp.kernels)}",
            )
        if len(gp.noise_variance) not in (1, n):
            fail(
                ("gp", "noise_variance"),
                f"must be one positive value or {n} (one per parameter), got {len(gp.noise_variance)}",
            )
        if isinstance(gp.mean, tuple) and len(gp.mean) not in (1, n):
            fail(("gp", "mean"), f"must be one mean or a list of {n} (one per parameter), got {len(gp.mean)}")
        if not kernels:
            return
        from gpff.campaign.kernel_spec import symmetry_centers

        dom = self.domain
        for i, spec in enumerate(gp.kernels):
            for kind, axes, center in symmetry_centers(spec):
                for axis, c in zip(axes, center):
                    if axis >= dom.dim:
                        fail(
                            ("gp", "kernels", i),
                            f"the {kind} kernel's axes {list(axes)} name position axis {axis}, but the domain "
                            f"has {dom.dim} (axes 0..{dom.dim - 1})",
                        )
                    lo, hi = dom.lower[axis], dom.upper[axis]
                    if not lo <= c <= hi:
                        fail(
                            ("gp", "kernels", i),
                            f"the {kind} kernel's center {c} m (axis {axis}) is outside the domain [{lo}, {hi}] m; "
                            "put the mirror point inside domain.lower .. domain.upper (in m)",
                        )

    def _check_design(self) -> None:
        n, design, dom = self.basis.n_parameters, self.design, self.domain
        if any(p >= n for p in design.parameters):
            fail(
                ("design", "parameters"),
                f"must list parameter indices in 0..{n - 1} (basis columns), got {list(design.parameters)}",
            )
        for name in ("positions", "initial"):
            for i, p in enumerate(getattr(design, name)):
                if len(p) != dom.dim:
                    fail(("design", name, i), f"must be a position with {dom.dim} coordinate(s), got {list(p)}")
                if any(x < lo or x > hi for x, lo, hi in zip(p, dom.lower, dom.upper)):
                    box = " x ".join(f"[{lo}, {hi}]" for lo, hi in zip(dom.lower, dom.upper))
                    fail(("design", name, i), f"= {list(p)} is outside the domain {box} m")
        initial = design.initial
        if len(set(initial)) != len(initial):
            fail(("design", "initial"), f"lists a position more than once: {[list(p) for p in initial]}")
        if len(initial) > self.stop.n_positions:
            fail(
                ("design", "initial"),
                f"has {len(initial)} positions, more than stop.n_positions = {self.stop.n_positions}",
            )
        if self.stop.min_gain is not None and design.strategy == "positions":
            fail(
                ("stop", "min_gain"),
                'needs an MI design (design.strategy = "a_priori_mi" or "sequential_mi"); listed positions have no '
                "information gain",
            )

    # -- the face the engine uses -------------------------------------------------------------------
    @property
    def seed(self) -> int:
        """``[campaign] seed``."""
        return self.campaign.seed

    @property
    def text(self) -> str:
        """The TOML record of this configuration: the file as read, or :meth:`to_toml` for one built in Python."""
        return self._text if self._text is not None else self.to_toml()

    def __eq__(self, other: object) -> bool:
        """Equal sections (the text it was read from does not count)."""
        if not isinstance(other, CampaignConfig):
            return NotImplemented
        return self.__dict__ == other.__dict__

    __hash__ = None  # type: ignore[assignment]  # kernel tables are dicts

    def model_copy(self, *, update: Mapping[str, Any] | None = None, deep: bool = False) -> CampaignConfig:
        """A copy (unvalidated with ``update``: prefer :meth:`replace`); an update drops the text read."""
        out = super().model_copy(update=update, deep=deep)
        if update:
            out._text = None
        return out

    def replace(self, **sections: Any) -> CampaignConfig:
        """A validated copy with some sections replaced (section models or tables), e.g. ``replace(stop={...})``."""
        return CampaignConfig.model_validate({**dict(self), **sections})

    def to_dict(self) -> dict[str, Any]:
        """The configuration as TOML-ready tables (unset optional keys left out)."""
        data = self.model_dump(mode="json", exclude_none=True)
        if not data["design"]["positions"]:
            del data["design"]["positions"]
        return dict(data)

    def to_toml(self, header: str = "") -> str:
        """TOML text of this configuration (tomli-w), ``header`` as leading ``#`` comments."""
        return dumps_toml(self.to_dict(), header)


# -- JSON Schema -------------------------------------------------------------------------------------
def _tidy(node: Any, in_properties: bool = False) -> Any:
    """Drop pydantic's generated titles and the null branches of optional keys (TOML has no null)."""
    if isinstance(node, list):
        return [_tidy(v) for v in node]
    if not isinstance(node, dict):
        return node
    out = {}
    for key, value in node.items():
        if not in_properties and key == "title":
            continue
        if not in_properties and key == "default" and value is None:
            continue
        out[key] = _tidy(value, in_properties=(key in ("properties", "$defs")) and not in_properties)
    items = out.pop("prefixItems", None)
    if items is not None:  # a fixed-length list of one type (ilc.data_trials): items + min/maxItems
        out = {**out, "items": items[0], "minItems": len(items), "maxItems": len(items)}
    branches = out.get("anyOf")
    if isinstance(branches, list) and {"type": "null"} in branches:
        rest = [b for b in branches if b != {"type": "null"}]
        del out["anyOf"]
        out = {**rest[0], **out} if len(rest) == 1 else {**out, "anyOf": rest}
    return out


def json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a campaign file, with every registered machine and model kind."""
    schema = _tidy(CampaignConfig.model_json_schema())
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "gpff campaign configuration",
        **schema,
    }


def generated_docs() -> dict[str, str]:
    """The generated files of docs/: ``{"campaign.schema.json": …, "campaigns.md": …}``."""
    from gpff.campaign.schema_docs import render_markdown

    schema = json_schema()
    return {
        "campaign.schema.json": json.dumps(schema, indent=2, ensure_ascii=False) + "\n",
        "campaigns.md": render_markdown(schema),
    }


def main(argv: list[str] | None = None) -> int:
    """``python -m gpff.campaign.schema --write-docs | --check-docs [--docs DIR]``."""
    parser = argparse.ArgumentParser(prog="python -m gpff.campaign.schema", description=__doc__.splitlines()[0])
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--write-docs", action="store_true", help="write campaigns.md and campaign.schema.json")
    what.add_argument("--check-docs", action="store_true", help="exit 1 if either differs from the schema")
    parser.add_argument("--docs", type=Path, default=DOCS, help=f"the docs folder (default: {DOCS})")
    args = parser.parse_args(argv)
    stale = []
    for name, text in generated_docs().items():
        path = args.docs / name
        if args.write_docs:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path}")
        elif not path.is_file() or path.read_text(encoding="utf-8") != text:
            stale.append(str(path))
    if stale:
        print(f"stale: {', '.join(stale)}; run python -m gpff.campaign.schema --write-docs", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
