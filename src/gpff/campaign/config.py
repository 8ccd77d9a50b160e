"""Campaign configuration: a TOML file read into a frozen, validated :class:`CampaignConfig`.

Every key is checked at the boundary, and so is every rule joining several
tables; a problem raises :class:`ConfigError` naming the key path
(``reference.smax``, ``machine.beam.lenght``) and what is expected. A key that
does not apply to the chosen ``kind`` (``outbox`` on a simulated beam,
``cmax`` on a fourth-order profile) is refused like any typo.

A configuration file is at most :data:`MAX_CONFIG_BYTES` long (read no further,
so ``/dev/zero`` or a huge file is refused, not read into memory) and nests
tables and lists at most :data:`MAX_NESTING` deep (kernel tables:
``MAX_KERNEL_DEPTH``).

The reference of every section and key is docs/campaigns.md (generated from the
schema, :mod:`gpff.campaign.schema`); commented examples are
``examples/beam-campaign.toml`` and ``examples/file-exchange-campaign.toml``.

In Python, build a configuration from a dict shaped like the file, or from the
section models::

    cfg = CampaignConfig.model_validate({"machine": {"kind": "beam"}, "reference": {...}, ...})
    cfg = CampaignConfig(machine=BeamMachineConfig(noise_std=1e-9), reference=FourthOrderReferenceConfig(...), ...)
    text = cfg.to_toml()                      # the record a campaign store keeps
    assert parse_config(text) == cfg
"""

from __future__ import annotations

import os
import stat
import tomllib
from pathlib import Path
from typing import Any

from gpff.campaign.schema import CampaignConfig
from gpff.campaign.schema_base import ConfigError, dumps_toml
from gpff.campaign.schema_sections import (
    DESIGN_MATRICES,
    MAX_CANDIDATES,
    BasisConfig,
    CampaignSection,
    DesignConfig,
    DomainConfig,
    FifthOrderReferenceConfig,
    FourthOrderReferenceConfig,
    GPConfig,
    ILCConfig,
    ReferenceConfig,
    StopConfig,
    TermConfig,
    check_grid_size,
    design_memory_gb,
    grid_counts,
)
from gpff.machines.registry import (
    BeamFields,
    BeamMachineConfig,
    BeamModelConfig,
    FileExchangeMachineConfig,
    MachineConfig,
    MassModelConfig,
    ModelConfig,
)

__all__ = [
    "DESIGN_MATRICES",
    "MAX_CANDIDATES",
    "MAX_CONFIG_BYTES",
    "MAX_NESTING",
    "SECTIONS",
    "BasisConfig",
    "BeamFields",
    "BeamMachineConfig",
    "BeamModelConfig",
    "CampaignConfig",
    "CampaignSection",
    "ConfigError",
    "DesignConfig",
    "DomainConfig",
    "FifthOrderReferenceConfig",
    "FileExchangeMachineConfig",
    "FourthOrderReferenceConfig",
    "GPConfig",
    "ILCConfig",
    "MachineConfig",
    "MassModelConfig",
    "ModelConfig",
    "ReferenceConfig",
    "StopConfig",
    "TermConfig",
    "design_memory_gb",
    "dumps_toml",
    "grid_counts",
    "load_config",
    "parse_config",
]

#: Longest configuration file, bytes (1 MB). The longest sensible one lists design.positions on a grid
#: of at most MAX_CANDIDATES (12,000) points, a few hundred kB; a file is read no further than this.
MAX_CONFIG_BYTES = 1_000_000
#: Deepest nesting of tables and lists in a configuration (the file itself is level 1; a kernel table
#: in gp.kernels is level 4, each nested kernel adds one or two).
MAX_NESTING = 32

#: The top-level tables of a campaign configuration ([campaign] is optional).
SECTIONS = tuple(CampaignConfig.model_fields)

#: The candidate-cap check (ConfigError naming domain.step); DomainConfig runs it when built.
_check_grid_size = check_grid_size


def load_config(path: str | Path) -> CampaignConfig:
    """Read and validate a TOML campaign configuration file."""
    p = Path(path)
    too_long = f"configuration file {p} is longer than {MAX_CONFIG_BYTES:,} bytes, the most a campaign file may be"
    try:
        with p.open("rb") as f:
            info = os.fstat(f.fileno())
            if stat.S_ISREG(info.st_mode) and info.st_size > MAX_CONFIG_BYTES:
                raise ConfigError(f"{too_long} ({info.st_size:,} bytes); is it the right file?")
            raw = f.read(MAX_CONFIG_BYTES + 1)  # a device or pipe: read no further than the bound
    except FileNotFoundError:
        raise ConfigError(f"configuration file {p} does not exist") from None
    except OSError as exc:
        raise ConfigError(f"cannot read configuration file {p}: {exc}") from None
    if len(raw) > MAX_CONFIG_BYTES:
        raise ConfigError(f"{too_long}; is it the right file?")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"cannot read configuration file {p}: {exc}") from None
    return parse_config(text.replace("\r\n", "\n").replace("\r", "\n"))  # newlines as read_text gives them


def parse_config(text: str, *, stored: bool = False, defer_kernels: bool = False) -> CampaignConfig:
    """Validate TOML text as a campaign configuration; ``text`` stays its record (``cfg.text``).

    ``stored=True`` reads the record of an existing campaign store: earlier
    gpff versions accepted and ignored keys of another kind in [machine] and
    [model] (``bandwidth_hz`` on a beam model, ``noise_std`` on a
    file-exchange machine), so such keys are dropped instead of refused. Every
    other check stays. ``defer_kernels=True`` checks the [gp] kernel tables'
    shape only, not the kernels they build (which imports scikit-learn): for a
    stored record whose GPs a command may not need; the full parse must follow
    before the kernels are used (:class:`gpff.campaign.engine.Campaign` does).
    """
    if len(text) > MAX_CONFIG_BYTES:
        raise ConfigError(f"the configuration is longer than {MAX_CONFIG_BYTES:,} characters, the most it may be")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(
            f"the configuration nests tables or lists too deep to parse; a campaign file nests at most {MAX_NESTING} "
            "levels"
        ) from None
    depth = _nesting(data)
    if depth > MAX_NESTING:
        raise ConfigError(
            f"the configuration nests tables or lists more than {MAX_NESTING} levels deep, the most a campaign "
            "file may nest"
        )
    cfg = CampaignConfig.model_validate(data, context={"stored": stored, "defer_kernels": defer_kernels})
    cfg._text = text
    return cfg


def _nesting(data: Any) -> int:
    """How deep tables and lists nest in ``data`` (a table alone: 1), counted without recursion.

    Stops counting once past :data:`MAX_NESTING`, so the result is exact up to MAX_NESTING + 1.
    """
    deepest, stack = 0, [(data, 1)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, dict):
            children: Any = value.values()
        elif isinstance(value, list):
            children = value
        else:
            continue
        deepest = max(deepest, depth)
        if deepest > MAX_NESTING:
            break
        stack.extend((child, depth + 1) for child in children)
    return deepest
