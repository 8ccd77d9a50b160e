"""docs/campaigns.md and docs/campaign.schema.json are generated from the schema, and agree with the parser.

Regenerate both with ``python -m gpff.campaign.schema --write-docs``.
"""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path
from typing import Any

import pytest

from gpff.campaign.config import CampaignConfig, load_config
from gpff.campaign.schema import DOCS, generated_docs, json_schema, main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))
REGENERATE = "python -m gpff.campaign.schema --write-docs"


@pytest.mark.parametrize("name", ["campaigns.md", "campaign.schema.json"])
def test_the_committed_docs_are_what_the_schema_generates(name):
    assert DOCS == ROOT / "docs"
    committed = (DOCS / name).read_text(encoding="utf-8")
    assert committed == generated_docs()[name], f"docs/{name} is stale; run `{REGENERATE}`"


def test_the_check_command_reports_stale_docs(tmp_path, capsys):
    assert main(["--write-docs", "--docs", str(tmp_path)]) == 0
    assert main(["--check-docs", "--docs", str(tmp_path)]) == 0
    (tmp_path / "campaigns.md").write_text("old", encoding="utf-8")
    assert main(["--check-docs", "--docs", str(tmp_path)]) == 1
    assert REGENERATE in capsys.readouterr().err


def test_the_reference_names_every_key_of_every_section():
    text = (DOCS / "campaigns.md").read_text(encoding="utf-8")
    for name in CampaignConfig.model_fields:
        assert f"## [{name}]" in text
    from gpff.machines.registry import machine_kinds, model_kinds

    sections = [e.section for e in (*machine_kinds().values(), *model_kinds().values())]
    from gpff.campaign import schema_sections as s

    sections += [
        s.CampaignSection,
        s.FourthOrderReferenceConfig,
        s.FifthOrderReferenceConfig,
        s.BasisConfig,
        s.ILCConfig,
        s.DomainConfig,
        s.GPConfig,
        s.DesignConfig,
        s.StopConfig,
    ]
    for section in sections:
        for key, field in section.model_fields.items():
            assert f"| `{key}` |" in text, (section.__name__, key)
            assert field.description, (section.__name__, key)
    assert "| `min_gain` | number | nats | none | > 0 |" in text


# ----------------------------------------------------------------------------- a small JSON Schema checker
def _errors(value: Any, node: dict[str, Any], defs: dict[str, Any], path: str = "") -> list[str]:
    """Violations of the JSON Schema keywords the campaign schema uses (an independent reading of it)."""
    if "$ref" in node:
        return _errors(value, defs[node["$ref"].rsplit("/", 1)[1]], defs, path)
    if "anyOf" in node:
        branches = [_errors(value, b, defs, path) for b in node["anyOf"]]
        return [] if any(not b for b in branches) else [f"{path}: no branch of anyOf fits {value!r}"]
    out = []
    kind = node.get("type")
    types = {"object": dict, "array": list, "string": str, "boolean": bool}
    if kind in ("number", "integer"):
        ok = isinstance(value, int if kind == "integer" else (int, float)) and not isinstance(value, bool)
        if not ok:
            return [f"{path}: not a {kind}: {value!r}"]
    elif kind in types and not isinstance(value, types[kind]):
        return [f"{path}: not a {kind}: {value!r}"]
    if "const" in node and value != node["const"]:
        out.append(f"{path}: {value!r} is not {node['const']!r}")
    if "enum" in node and value not in node["enum"]:
        out.append(f"{path}: {value!r} not in {node['enum']}")
    for key, test in (
        ("minimum", lambda v, b: v >= b),
        ("exclusiveMinimum", lambda v, b: v > b),
        ("maximum", lambda v, b: v <= b),
        ("exclusiveMaximum", lambda v, b: v < b),
    ):
        if key in node and not test(value, node[key]):
            out.append(f"{path}: {value!r} violates {key} {node[key]}")
    if isinstance(value, list):
        if len(value) < node.get("minItems", 0) or len(value) > node.get("maxItems", len(value)):
            out.append(f"{path}: {len(value)} items")
        for i, item in enumerate(value):
            out += _errors(item, node.get("items", {}), defs, f"{path}[{i}]")
    if isinstance(value, str) and len(value) < node.get("minLength", 0):
        out.append(f"{path}: too short")
    if isinstance(value, dict):
        props = node.get("properties", {})
        out += [f"{path}: missing {k}" for k in node.get("required", []) if k not in value]
        if node.get("additionalProperties") is False:
            out += [f"{path}: unknown key {k}" for k in value if k not in props]
        for k, v in value.items():
            if k in props:
                out += _errors(v, props[k], defs, f"{path}.{k}" if path else k)
    return out


def _check(data: dict[str, Any]) -> list[str]:
    schema = json_schema()
    return _errors(data, schema, schema["$defs"])


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_every_example_parses_and_fits_the_json_schema(path):
    load_config(path)  # every key is in the schema (unknown keys are refused)
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    assert _check(data) == []
    assert _check(load_config(path).to_dict()) == []


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_keys_commented_out_in_the_examples_are_keys_of_their_table(path):
    """``# std_tolerance = 1e-7`` in [stop] must be a key that [stop] takes, once uncommented."""
    schema = json_schema()
    defs, table, found = schema["$defs"], None, 0
    for line in path.read_text(encoding="utf-8").splitlines():
        header = re.match(r"#?\s*\[([a-z_.]+)\]", line)
        if header:
            table = header.group(1)
            continue
        key = re.match(r"#\s*([a-z_]+)\s*=\s*\S", line)
        if key is None or table is None:
            continue
        options = [schema]  # the table's models (one per kind)
        for part in table.split("."):
            nodes = [o["properties"][part] for o in options if part in o.get("properties", {})]
            options = [defs[r["$ref"].rsplit("/", 1)[1]] for n in nodes for r in n.get("anyOf", [n]) if "$ref" in r]
        assert any(key.group(1) in o["properties"] for o in options), f"[{table}] has no key {key.group(1)}"
        found += 1
    assert found >= 1


@pytest.mark.parametrize(
    "table, change",
    [
        ("machine", {"outbox": "x"}),
        ("reference", {"cmax": 3.0}),
        ("reference", {"distance": True}),
        ("domain", {"step": [0.0]}),
        ("ilc", {"data_trials": [1, 2, 3]}),
        ("stop", {"min_gain": -1.0}),
    ],
)
def test_the_json_schema_refuses_what_the_parser_refuses(table, change):
    data = load_config(EXAMPLES[0]).to_dict()
    assert _check(data) == []
    data[table] = {**data[table], **change}
    assert _check(data) != []
    with pytest.raises(ValueError):
        CampaignConfig.model_validate(data)


def test_the_schema_file_is_json_with_every_kind():
    schema = json.loads((DOCS / "campaign.schema.json").read_text(encoding="utf-8"))
    assert schema["$schema"].endswith("2020-12/schema") and schema["additionalProperties"] is False
    kinds = {
        json.dumps(d["properties"]["kind"].get("const"))
        for d in schema["$defs"].values()
        if "kind" in d.get("properties", {})
    }
    assert kinds == {'"beam"', '"file-exchange"', '"mass"', '"wirebonder"', '"fourth_order"', '"fifth_order"'}
