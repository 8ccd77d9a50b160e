"""The section bases of ``[machine]`` and ``[model]``, the limits they share, and the rigid-mass ILC model.

A machine kind's section derives from :class:`MachineConfig`, a model kind's from
:class:`ModelConfig` (registered in :mod:`gpff.machines.registry`, which re-exports
every public name here).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from gpff.campaign.schema_axes import PerAxis
from gpff.campaign.schema_base import Section, Text, fail, key_field

__all__ = ["CAMPAIGN_FILES", "MAX_BANDWIDTH_FRACTION", "MachineConfig", "MassModelConfig", "ModelConfig"]


#: Highest feedback crossover as a fraction of the sampling frequency 1/ts (a tenth: 1/5 of Nyquist).
#: A sampled lead controller (ratio 3, pole at 3x the crossover) loses its phase margin near Nyquist:
#: measured on the mass model at ts = 1 ms, stable at 100 Hz and unstable from 150 Hz.
MAX_BANDWIDTH_FRACTION = 0.1

#: Names in a campaign directory that belong to the campaign itself (its store, the store's SQLite
#: companions and the store being created, the default report folder): no outbox or inbox may be one.
CAMPAIGN_FILES = (
    "campaign.sqlite",
    "campaign.sqlite-journal",
    "campaign.sqlite-wal",
    "campaign.sqlite-shm",
    "campaign.sqlite.tmp",
    "report",
)


def _check_bandwidth(bandwidth_hz: float, key: str, cfg: Any) -> None:
    """Refuse a crossover above MAX_BANDWIDTH_FRACTION / reference.ts (``key``: the root key path)."""
    ts = cfg.reference.ts
    limit = MAX_BANDWIDTH_FRACTION / ts
    if bandwidth_hz > limit:
        fail(
            tuple(key.split(".")),
            f"= {bandwidth_hz:g} Hz is above {MAX_BANDWIDTH_FRACTION:g}/reference.ts = {limit:.6g} Hz (a tenth of "
            f"the sampling frequency, reference.ts = {ts:g} s): a sampled feedback loop that fast is unstable; "
            "lower the bandwidth or sample faster",
        )


# -- the section bases ---------------------------------------------------------------------------
class MachineConfig(Section):
    """``[machine]``: which machine runs the trials (``kind``) and its settings."""

    path = "machine"
    kind: Text = key_field(..., "machine kind (see the kinds below)")

    def check_campaign(self, cfg: Any) -> None:
        """Checks against the rest of the configuration ``cfg``; raise with :func:`fail` (root key path)."""

    def describe(self) -> str:
        """One line for reports: the kind and what it is."""
        return self.kind

    def check_directory(self, directory: str | Path) -> None:
        """Checks against the campaign's own directory, once it is known (``init``); raise ConfigError.

        Nothing to check by default; a kind with folders of its own (file exchange) overrides it.
        """


class ModelConfig(Section):
    """``[model]``: the ILC model SĜ, a nominal closed loop (position independent)."""

    path = "model"
    kind: Text = key_field(..., "model kind (see the kinds below)")

    def check_campaign(self, cfg: Any) -> None:
        """Checks against the rest of the configuration ``cfg``; raise with :func:`fail` (root key path)."""


class MassModelConfig(ModelConfig):
    """``kind = "mass"``: a rigid mass 1/(m s²) under a lead controller of crossover ``bandwidth_hz``.

    Several axes: ``mass`` and ``bandwidth_hz`` take one value per axis (or one shared by
    all), and the model is decentralised: one mass and one lead controller per axis, no
    coupling (a diagonal MIMO loop).
    """

    kind: Literal["mass"] = key_field("mass", "a rigid mass")
    mass: PerAxis = key_field(..., "the mass m; one, or one per axis of the reference", unit="kg")
    bandwidth_hz: PerAxis = key_field(
        4.0, "crossover frequency of the lead controller, at most 0.1/reference.ts; one, or one per axis", unit="Hz"
    )

    def check_campaign(self, cfg: Any) -> None:
        """A crossover below a tenth of the sampling frequency; one value, or one per axis of the reference."""
        n_axes = getattr(cfg.reference, "n_axes", 1)
        for key in ("mass", "bandwidth_hz"):
            value = getattr(self, key)
            if isinstance(value, tuple) and len(value) != n_axes:
                fail(
                    ("model", key),
                    f"has {len(value)} values, but the reference has {n_axes} axes; give one value per axis, "
                    "or one number shared by all",
                )
        for a, bandwidth in enumerate(self.per_axis("bandwidth_hz", n_axes)):
            index = f"[{a}]" if isinstance(self.bandwidth_hz, tuple) else ""
            _check_bandwidth(bandwidth, f"model.bandwidth_hz{index}", cfg)

    def per_axis(self, key: str, n_axes: int) -> tuple[float, ...]:
        """``mass`` (kg) or ``bandwidth_hz`` (Hz) for each of ``n_axes`` axes."""
        value = getattr(self, key)
        return tuple(value) if isinstance(value, tuple) else (float(value),) * n_axes

    @property
    def n_axes(self) -> int:
        """Axes the keys name (1 unless a key is a list)."""
        return max(len(v) if isinstance(v, tuple) else 1 for v in (self.mass, self.bandwidth_hz))
