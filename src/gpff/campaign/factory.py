"""Build the campaign's objects (reference, basis, loops, machine, GP) from its configuration.

Machines and ILC models are found by their ``kind`` in :mod:`gpff.machines.registry`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from gpff.basis import Basis, Term
from gpff.campaign.config import (
    BeamFields,
    CampaignConfig,
    ConfigError,
    DomainConfig,
    FifthOrderReferenceConfig,
    GPConfig,
    MassModelConfig,
    ModelConfig,
    ReferenceConfig,
    grid_counts,
)
from gpff.campaign.schema_sections import grid_axis
from gpff.machines.base import Machine
from gpff.machines.registry import MachineContext, beam_from_fields, machine_kind, model_kind
from gpff.trajectory import Profile, fifth_order, fourth_order

if TYPE_CHECKING:  # pragma: no cover
    from gpff.gp import ParameterModel  # imported when first needed: scikit-learn and scipy with it
    from gpff.loop import ClosedLoop  # imported when first needed: python-control (and matplotlib) with it

__all__ = [
    "build_basis",
    "build_beam",
    "build_machine",
    "build_model_loop",
    "build_parameter_model",
    "build_reference",
    "candidate_grid",
]


def build_reference(cfg: ReferenceConfig) -> Profile | list[Profile]:
    """The motion profile of every trial: one Profile, or one per axis (all of the same length).

    Several axes all start at t = 0 with the same ``ts``; a shorter move is held at its end
    (samples at rest appended), so every axis has the samples of the longest move plus
    ``settle_time``.
    """
    profiles = []
    for a in range(cfg.n_axes):
        try:
            distance, vmax, amax, jmax, smax = (
                cfg.per_axis(k)[a] for k in ("distance", "vmax", "amax", "jmax", "smax")
            )
            if isinstance(cfg, FifthOrderReferenceConfig):
                motion = fifth_order(distance, vmax, amax, jmax, smax, cfg.per_axis("cmax")[a], cfg.ts)
            else:
                motion = fourth_order(distance, vmax, amax, jmax, smax, cfg.ts)
            profiles.append(motion.with_settle(cfg.settle_time))
        except ValueError as exc:
            where = "[reference]" if cfg.n_axes == 1 else f"[reference] axis {a} ({cfg.axis_names[a]})"
            raise ConfigError(f"{where}: {exc}") from None
    if len(profiles) == 1:
        return profiles[0]
    n = max(p.n_samples for p in profiles)
    try:  # k more samples at rest: settle_time = k sample periods
        return [p.with_settle((n - p.n_samples) * p.sample_period) for p in profiles]
    except ValueError as exc:
        raise ConfigError(f"[reference]: {exc}") from None


def build_basis(cfg: CampaignConfig) -> Basis:
    """The feedforward basis Ψ: plain derivative columns of one axis, or the terms' block basis (eq. 37)."""
    shift = cfg.basis.time_shift_s(cfg.reference.ts)
    if cfg.basis.derivatives is not None:
        return Basis.derivatives(list(cfg.basis.derivatives), time_shift=shift)
    terms = tuple(Term(t.order, t.function, t.axis, t.source_axis) for t in cfg.basis.columns)
    return Basis(terms, n_axes=cfg.reference.n_axes, time_shift=shift)


def build_beam(fields: BeamFields | dict[str, Any], key: str) -> Any:
    """A FlexibleBeam from a ``[machine.beam]``/``[model.beam]`` table (``key`` names it in messages)."""
    return beam_from_fields(fields, key)


def build_model_loop(cfg: ModelConfig, ts: float, n_axes: int = 1) -> ClosedLoop:
    """The ILC model closed loop whose SĜ filters the basis (its ``kind`` from the registry); ts in s.

    ``n_axes``: the reference's axes; a ``"mass"`` model with one mass and bandwidth gets them
    on every axis, and a loop of another number of axes is refused.
    """
    if isinstance(cfg, MassModelConfig) and n_axes > cfg.n_axes:
        cfg = MassModelConfig(mass=cfg.per_axis("mass", n_axes), bandwidth_hz=cfg.per_axis("bandwidth_hz", n_axes))
    loop = model_kind(cfg.kind).build(cfg, ts)
    if getattr(loop, "n_axes", n_axes) != n_axes:
        raise ConfigError(
            f"model.kind = {cfg.kind!r} builds a loop of {loop.n_axes} axes, but the reference has {n_axes}; "
            "choose a model of as many axes as [reference]"
        )
    return loop


def candidate_grid(cfg: DomainConfig) -> NDArray[np.float64]:
    """Candidate positions (n̄, d), m: a tensor grid ``lower + k·step`` up to ``upper`` (C order).

    Each coordinate is ``lower + k·step`` exactly on the grid: computed in
    decimal from the numbers as written and rounded once to the nearest float
    (``-0.25 + 249·0.001`` is ``-0.001``, not ``-0.0010000000000000009``).
    """
    axes = [np.array(grid_axis(lo, st, count)) for lo, st, count in zip(cfg.lower, cfg.step, grid_counts(cfg))]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([m.reshape(-1) for m in mesh])


def build_parameter_model(cfg: GPConfig, domain: DomainConfig, seed: int, *, optimize: bool) -> ParameterModel:
    """Independent GPs per parameter; hyperparameters fitted only when ``optimize``."""
    from gpff.campaign.kernel_spec import build_kernel
    from gpff.gp import ParameterModel

    kernels = [build_kernel(spec) for spec in cfg.kernels]
    return ParameterModel(
        kernels if len(kernels) > 1 else kernels[0],
        mean=list(cfg.mean) if isinstance(cfg.mean, tuple) else cfg.mean,
        noise_variance=list(cfg.noise_variance) if len(cfg.noise_variance) > 1 else cfg.noise_variance[0],
        noise_variance_bounds="auto" if optimize else "fixed",
        domain=np.column_stack([domain.lower, domain.upper]),
        optimizer="L-BFGS-B" if optimize else None,
        n_restarts=cfg.n_restarts,
        random_state=seed,
        min_unique_positions=cfg.min_positions_to_fit,
    )


def build_machine(cfg: CampaignConfig, directory: Path, start_trial: int, campaign_id: str | None = None) -> Machine:
    """The machine named in the configuration (its ``kind`` from the registry).

    A simulated machine's noise resumes at ``start_trial``; ``campaign_id``
    goes into the requests of a file-exchange machine.
    """
    context = MachineContext(cfg, Path(directory), start_trial, campaign_id)
    return machine_kind(cfg.machine.kind).build(cfg.machine, context)
