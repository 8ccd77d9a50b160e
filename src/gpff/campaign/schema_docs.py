"""docs/campaigns.md, the configuration reference, rendered from the JSON Schema of a campaign file.

Every section and key with its type, unit, default, allowed values and
description comes from the schema (:func:`gpff.campaign.schema.json_schema`);
only the introduction and the kernel-table summary are written here.
Regenerate with ``python -m gpff.campaign.schema --write-docs``.
"""

from __future__ import annotations

import re
from typing import Any

__all__ = ["render_markdown"]

_INTRO = """\
# Campaign configuration reference

<!-- Generated from the schema (src/gpff/campaign/schema*.py, src/gpff/machines/registry.py) by
     `python -m gpff.campaign.schema --write-docs`; a test fails when this file is stale. -->

A campaign (`gpff campaign init DIR --config FILE`) is configured by one TOML file with the
tables below; `examples/beam-campaign.toml` (a simulated beam) and
`examples/file-exchange-campaign.toml` (a real machine through files) are commented examples.
Units are SI throughout (m, s, N, kg), positions are in m.

Every key is checked when the file is read: a wrong type (a boolean is not a number), a
non-finite or out-of-range number, a missing key and an unknown key — including a key that
belongs to another `kind`, such as `outbox` on a simulated beam or `cmax` on a fourth-order
profile — stop `init` with one line naming the key path, e.g.
`[machine.beam]: unknown key lenght (did you mean length?); it takes …`.

**Limits.** A campaign file is at most 1,000,000 bytes (it is read no further, so a device or
pipe without end is refused) and nests tables and lists at most 32 levels deep (kernel tables at
most 8). Physical settings have ranges that say why, checked against the other tables: a
derivative order of a `[basis]` column is at most the profile's order (4 for `fourth_order`, 5
for `fifth_order`: above it the derivatives are zero between the switching instants); every
`bandwidth_hz` is at most 0.1/`reference.ts` (a tenth of the sampling frequency: a sampled lead
loop that fast is unstable); the move, at least `distance`/`vmax` long, spans at least 10
samples of `reference.ts`; `reference.distance` is at least 1e-9 m; `machine.noise_std` is at
most `reference.distance`; `ilc.we` lies in [1e-30, 1e30] and `ilc.wf` at most 1e30 (the ILC
update squares them with the basis); `gp.n_restarts` is at most 100.

**Folders.** `outbox` and `inbox` of a file-exchange machine are either relative — a folder
inside the campaign directory (no `..`, not the directory itself, not one of the campaign's own
files: `campaign.sqlite` and its companions, `report`) — or absolute (a folder shared with the
machine, or by several campaigns). No control characters (NUL, line breaks). `outbox` and
`inbox` may be the same folder: request and measured files have different names.

**Editors.** `docs/campaign.schema.json` is the JSON Schema (draft 2020-12) of a campaign file:
an editor that checks TOML against a JSON Schema completes keys, shows these descriptions and
flags wrong values while the file is written (Taplo-based editors, for instance, take a first
line `#:schema ../docs/campaign.schema.json`, the path relative to the TOML file).

**Python.** A configuration can be built without a file, from a dict shaped like the file or
from the section models, and written back as the TOML record a campaign store keeps:

```python
from gpff.campaign.config import CampaignConfig, parse_config

cfg = CampaignConfig.model_validate({"machine": {"kind": "beam", "noise_std": 1e-9}, "reference": {...}, ...})
text = cfg.to_toml()            # tomli-w; parse_config(text) == cfg
cfg2 = cfg.replace(stop={"n_positions": 8})   # a validated copy
```

The section models (`BeamMachineConfig`, `FourthOrderReferenceConfig`, `BasisConfig`, …, all in
`gpff.campaign.config`) take the same keys by keyword; a bad value raises `ConfigError` with the
same message as in a file.

**Kinds.** `[machine] kind` and `[model] kind` come from a registry
(`gpff.machines.registry.register_machine(kind, section_model, build)` and `register_model`): a new
simulated machine is one section model and one constructor.
"""

_AXES = """\
## Multi-axis campaigns

A campaign moves one axis or several at once. For one axis every bound of `[reference]` is a
number and `[basis] derivatives` lists the derivative columns. For several axes:

- `[reference]`: `distance`, `vmax`, `amax`, `jmax`, `smax` (and `cmax`) each take a list with
  one value per axis, or one number shared by every axis; every list has the same length, the
  number of axes. `axes` names them (letters; default `x`, `y`, `z`, …). All axes start at
  t = 0 with the same `ts`; an axis whose move is shorter is held at its end, so every axis has
  the samples of the longest move plus `settle_time`. The move of every axis must span at least
  10 samples (the message names the axis, e.g. `reference.distance[1]`).
- `[basis] terms`: the columns of the block basis (docs/method.md, eq. 37) in parameter order,
  one inline table each with `axis` (the force axis, 0-based, default 0), `order` (the
  derivative order, at most the profile's), `function` (ψ: `"identity"`, `"sign"` or `"abs"`;
  default `"identity"`) and `source_axis` (the reference axis differentiated, default `axis`).
  Give `terms` or `derivatives`, not both; `derivatives` is for a single-axis reference.
- Signals are (N, n_axes): the feedforward, the reference and the measured error; the ILC update
  stacks the axes (docs/method.md), the error 2-norm and peak are taken over all axes, and
  `machine.max_error` bounds the peak of every axis. Request and measurement files of a
  file-exchange machine hold (N, n_axes) signals with the axis names (CSV columns `error_x`,
  `error_y`, …).
- `[model] kind = "mass"` takes `mass` and `bandwidth_hz` per axis (or one shared): a
  decentralised model, one rigid mass under its own lead controller per axis. The beam machine
  and model move one axis only.
- The position domain is independent of the axes: a 2-D domain (two entries in `domain.lower`)
  over which a 2-axis move is learned is the typical case; `gpff campaign report` then shows each
  parameter's GP mean and standard deviation as heat maps over the domain with the training
  positions.

```toml
[reference]
kind = "fourth_order"
axes = ["x", "y"]
distance = [0.5e-3, 0.3e-3]   # m, one per axis
vmax = 1e-3                   # shared by both axes
amax = [1e-2, 2e-2]
jmax = 0.25
smax = 20.0
ts = 1e-3

[basis]
terms = [
  { axis = 0, order = 2 },                        # x: acceleration [kg]
  { axis = 1, order = 2 },                        # y: acceleration [kg]
  { axis = 1, order = 1, function = "sign" },     # y: Coulomb friction [N]
]

[model]
kind = "mass"
mass = [2.0, 1.0]             # kg, one per axis
bandwidth_hz = 10.0
```
"""

_KERNELS = """\
## Kernel tables

A kernel (`gp.kernels`) is a table with a `type` and its fields; they compose:

| type | keys | kernel |
|---|---|---|
| `rbf` | `length_scale` (m; one, or one per axis), `variance` (unit²) | σ² · RBF |
| `matern` | `length_scale`, `variance`, `nu` (0.5, 1.5 or 2.5; default 2.5) | σ² · Matérn |
| `periodic` | `length_scale`, `periodicity` (m), `variance` | σ² · ExpSineSquared |
| `reflective` | `base` (a kernel table), `axes` (default [0]), `center` (m, default 0), `normalized` (boolean) | symmetric about `center` (eq. 35) |
| `folded` | `base`, `axes`, `center` | the base kernel of \\|p − center\\| |
| `on_axes` | `base`, `axes` | the base kernel of some position axes |
| `sum` | `terms` (a list of two or more kernel tables) | sum |
| `product` | `factors` (a list of two or more kernel tables) | product |

Every hyperparameter may carry `*_bounds = [low, high]` or `"fixed"` (e.g.
`length_scale_bounds = "fixed"`). Every number must be finite (length scales, periodicities and
variances > 0); an unknown key is refused. A `reflective` or `folded` kernel's `center` must lie
inside the domain, on one of its axes. Kernel tables nest (`base`, `terms`, `factors`) at most 8
deep.
"""


def _rst(text: str) -> str:
    """reStructuredText markup of docstrings to Markdown."""
    text = re.sub(r":\w+:`~?(?:[\w.]+\.)?([^`]+)`", r"`\1`", text)
    return text.replace("``", "`")


def _cell(text: str) -> str:
    return " ".join(_rst(text).split()).replace("|", "\\|")


def _number(x: Any) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return f"{x:g}" if x != 0 and (abs(x) >= 1e5 or abs(x) < 1e-3) else repr(x)
    return str(x)


def _value(v: Any) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + "}"
    return _number(v)


def _type(node: dict[str, Any]) -> str:
    if "$ref" in node:
        return "table"
    if "anyOf" in node:
        return " or ".join(dict.fromkeys(_type(b) for b in node["anyOf"]))
    if "const" in node or "enum" in node:
        values = [node["const"]] if "const" in node else node["enum"]
        return "string" if all(isinstance(v, str) for v in values) else "number"
    kind = node.get("type")
    if kind == "array":
        inner = _type(node.get("items", {}))
        if node.get("minItems") == node.get("maxItems") is not None:
            return f"list of {node['minItems']} {inner}s"
        return f"list of ({inner})" if " or " in inner else f"list of {inner}s"
    if kind == "object":
        return "table"
    return str(kind or "any")


def _bounds(node: dict[str, Any]) -> list[str]:
    out = []
    for key, sign in (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="), ("exclusiveMaximum", "<")):
        if key in node:
            out.append(f"{sign} {_number(node[key])}")
    return out


def _allowed(node: dict[str, Any]) -> str:
    if "const" in node:
        return _value(node["const"])
    if "enum" in node:
        return ", ".join(_value(v) for v in node["enum"])
    if "anyOf" in node:  # one value or a list of them: the value's bounds
        parts = [p.removeprefix("each ") for p in (_allowed(b) for b in node["anyOf"]) if p]
        return "; ".join(dict.fromkeys(parts))
    bounds = _bounds(node)
    if node.get("type") == "array":
        inner = _allowed(node.get("items", {}))
        return f"each {inner}" if inner else ""
    return ", ".join(bounds)


def _default(node: dict[str, Any], required: bool, table: str) -> str:
    if required:
        return "**required**"
    if "default_text" in node:
        return node["default_text"]
    if "default" not in node:
        return "none"
    if isinstance(node["default"], dict):
        return f"see [{table}]"
    return _value(node["default"])


def _resolve(node: dict[str, Any], defs: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """The definitions a property refers to: one table, or one per kind."""
    refs = node["anyOf"] if "anyOf" in node else [node]
    return [(r["$ref"].rsplit("/", 1)[1], defs[r["$ref"].rsplit("/", 1)[1]]) for r in refs if "$ref" in r]


def _table(name: str, model: dict[str, Any], defs: dict[str, Any], out: list[str], done: dict[str, str]) -> None:
    """The key table of one section model, then its sub-tables."""
    props, required = model.get("properties", {}), set(model.get("required", []))
    out += ["", "| key | type | unit | default | allowed | description |", "|---|---|---|---|---|---|"]
    nested = []
    for key, node in props.items():
        row = [f"`{key}`", _type(node), node.get("unit", ""), _default(node, key in required, f"{name}.{key}")]
        row += [_allowed(node), _cell(node.get("description", ""))]
        out.append("| " + " | ".join(_cell(c) if i < 5 else c for i, c in enumerate(row)) + " |")
        if "$ref" in node:
            nested.append((f"{name}.{key}", _resolve(node, defs)[0]))
    for sub, (ref, sub_model) in nested:
        out += ["", f"### [{sub}]", ""]
        if ref in done:
            out.append(f"The same keys as [{done[ref]}].")
            continue
        done[ref] = sub
        out.append(_rst(sub_model.get("description", "")))
        _table(sub, sub_model, defs, out, done)


def render_markdown(schema: dict[str, Any]) -> str:
    """docs/campaigns.md from the JSON Schema of a campaign file."""
    defs = schema.get("$defs", {})
    required = set(schema.get("required", []))
    out = [_INTRO, "## Sections", "", "| table | required | what |", "|---|---|---|"]
    for name, node in schema["properties"].items():
        out.append(
            f"| [[{name}]](#{name}) | {'yes' if name in required else 'no'} | {_cell(node.get('description', ''))} |"
        )
    done: dict[str, str] = {}
    for name, node in schema["properties"].items():
        out += ["", f"## [{name}]", ""]
        kinds = _resolve(node, defs)
        if len(kinds) == 1:
            out.append(_rst(kinds[0][1].get("description", "")))
            _table(name, kinds[0][1], defs, out, done)
            continue
        out.append(
            "The keys depend on `kind`; a key of another kind is refused. Kinds: "
            + ", ".join(f"`{_value(m['properties']['kind'].get('const'))}`" for _, m in kinds)
            + "."
        )
        for _, model in kinds:
            kind = model["properties"]["kind"].get("const")
            out += ["", f"### [{name}] kind = {_value(kind)}", "", _rst(model.get("description", ""))]
            _table(name, model, defs, out, done)
    rules = schema.get("description", "").split("\n\n", 1)[-1]
    out += ["", "## Rules across sections", "", _rst(rules), "", _AXES, "", _KERNELS]
    text = "\n".join(out)
    text = re.sub(r"\n{3,}", "\n\n", text)
    return text.rstrip("\n") + "\n"
