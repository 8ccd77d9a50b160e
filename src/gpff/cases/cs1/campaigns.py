"""CS1's learning phases as campaigns on the simulated beam (docs/method.md, 'Campaigns').

The grid training and the MI training are each one :class:`~gpff.campaign.Campaign`
with its own SQLite store: the grid campaign learns at the listed positions
(design ``positions``); the MI campaign designs its positions itself, a priori,
with the snap GP's hyperparameters fixed to those fitted on the grid data
(design ``a_priori_mi``), and its decisions (positions, gains ½ ln δ, δ over the
candidates) are the study's MI design. Each configuration is built here as a
:class:`~gpff.campaign.config.CampaignConfig` (:func:`training_config`); its TOML
text is only the record the store keeps, under a ``# gpff cs1:`` comment that
marks the store as an output of ``gpff cs1``. The stores are kept
(``DIR/campaigns/…``) so that ``gpff campaign status/report`` work on them, and a
repeated ``gpff cs1`` with the same settings resumes them instead of relearning.
"""

from __future__ import annotations

import dataclasses
import tempfile
from collections.abc import Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from gpff.campaign.config import (
    BasisConfig,
    BeamFields,
    BeamMachineConfig,
    BeamModelConfig,
    CampaignConfig,
    CampaignSection,
    DesignConfig,
    DomainConfig,
    FourthOrderReferenceConfig,
    GPConfig,
    ILCConfig,
    StopConfig,
)
from gpff.cases._stores import basis_time_shift, open_or_init, run_keeping_warnings
from gpff.cases.cs1.config import CS1Config

__all__ = ["HEADER_MARK", "TrainingResult", "kernel_spec", "run_training_campaign", "training_config"]

Array = NDArray[np.float64]
#: Every configuration record stored by these campaigns starts with this comment (marks them as outputs of gpff cs1).
HEADER_MARK = "# gpff cs1:"
_HEADER = "gpff cs1: {}"  # the first comment line, HEADER_MARK once written


@dataclasses.dataclass(frozen=True)
class TrainingResult:
    """What a training campaign learned and decided.

    Attributes
    ----------
    positions : ndarray, shape (n,)
        Training positions in the order learned (the campaign's decisions), m.
    theta : ndarray, shape (n, nθ)
        θ after the last trial at each position (the GP data).
    gains : ndarray, shape (k,)
        ½ ln δ of the MI picks (``DecisionRecord.gain``; empty for a listed design), nats.
    deltas : ndarray, shape (k, n̄)
        δ(p) over the candidates before each MI pick (``DecisionRecord.deltas``; NaN at selected ones).
    warnings : tuple of str
        The warnings the campaign raised while it decided and learned (the MI design's numerical guards),
        verbatim, each once; a resumed campaign reports those its store kept.
    directory : Path or None
        Where the campaign store is kept (None: a temporary folder, removed).
    """

    positions: Array
    theta: Array
    gains: Array
    deltas: Array
    warnings: tuple[str, ...]
    directory: Path | None


#: scikit-learn's default hyperparameter bounds, written out so that a kernel built from the table
#: (:func:`gpff.cases.cs1.interpolation.symmetric_kernel`) is the very kernel scikit-learn would make.
SKLEARN_DEFAULT_BOUNDS = (1e-5, 1e5)


def kernel_spec(name: str, signal_variance: float, length_scale: float, *, fixed: bool = True) -> dict[str, Any]:
    """The kernel table of CS1's symmetric prior ``name`` about p = 0: the one definition of that prior.

    Base kernel ``σ_f · exp(−(p − p')²/(2ℓ²))`` on positions in m, wrapped by the symmetry ``name``
    (see :data:`~gpff.cases.cs1.config.KERNELS`). ``fixed`` freezes σ_f and ℓ (the campaigns' a priori
    design); otherwise they may be fitted within scikit-learn's default bounds.
    """
    if name not in ("reflective", "normalized", "folded"):
        raise ValueError(f"kernel must be 'reflective', 'normalized' or 'folded', got {name!r}")
    bounds: Any = "fixed" if fixed else list(SKLEARN_DEFAULT_BOUNDS)
    base = {
        "type": "rbf",
        "length_scale": float(length_scale),
        "variance": float(signal_variance),
        "length_scale_bounds": bounds,
        "variance_bounds": bounds,
    }
    if name == "folded":
        return {"type": "folded", "axes": [0], "center": 0.0, "base": base}
    return {"type": "reflective", "axes": [0], "center": 0.0, "normalized": name == "normalized", "base": base}


def _beam_fields(config: CS1Config) -> BeamFields:
    beam = config.beam
    return BeamFields(**{f.name: getattr(beam, f.name) for f in dataclasses.fields(beam) if f.init})


def training_config(
    config: CS1Config,
    snap_kernel: dict[str, Any],
    noise_variance: float,
    *,
    positions: Sequence[float] | None = None,
    update: Literal["model", "data_driven"] = "model",
) -> CampaignConfig:
    """The campaign configuration of one CS1 training phase.

    Parameters
    ----------
    config
        The study configuration (beam, reference, ILC, candidates, MI start).
    snap_kernel
        Kernel table of the snap-parameter GP (see :func:`kernel_spec`).
    noise_variance
        Its (fixed) noise variance, (kg s²)².
    positions : sequence of float, optional
        Learn at these positions (m), in order (design ``positions``); None: the a priori MI
        design of the snap GP from ``config.design_start`` (design ``a_priori_mi``).
    update
        The ILC update law, ``"model"`` or ``"data_driven"``.
    """
    orders = tuple(int(k) for k in config.basis_orders)
    snap = orders.index(4)
    # the other parameters' GPs only serve the campaigns' own reports: a symmetric prior of
    # (0.1 kg)² variance and 0.2 m length scale, like the beam (CS1 itself uses the centre's θ_fa)
    kernels = [kernel_spec("normalized", 1e-2, 0.2) for _ in orders]
    noise = [1e-8 for _ in orders]
    kernels[snap], noise[snap] = snap_kernel, float(noise_variance)
    if positions is None:
        design = DesignConfig(strategy="a_priori_mi", initial=((float(config.design_start),),), parameters=(snap,))
    else:
        design = DesignConfig(strategy="positions", positions=tuple((float(p),) for p in positions), parameters=(snap,))
    lo, hi = config.candidate_range
    beam = _beam_fields(config)
    n = int(config.n_trials)
    return CampaignConfig(
        campaign=CampaignSection(seed=int(config.seed)),
        machine=BeamMachineConfig(noise_std=float(config.noise_std), beam=beam),
        reference=FourthOrderReferenceConfig(
            distance=config.distance,
            vmax=config.vmax,
            amax=config.amax,
            jmax=config.jmax,
            smax=config.smax,
            ts=config.ts,
            settle_time=config.settle_time,
        ),
        basis=BasisConfig(derivatives=orders, time_shift=basis_time_shift(config.basis_time_shift, config.ts)),
        model=BeamModelConfig(position=(float(config.model_position),), beam=beam),
        ilc=ILCConfig(trials=n, data_trials=(n, n), update=update),
        domain=DomainConfig(lower=(float(lo),), upper=(float(hi),), step=(float(config.candidate_step),)),
        gp=GPConfig(optimize=False, noise_variance=tuple(noise), kernels=tuple(kernels)),
        design=design,
        stop=StopConfig(n_positions=int(config.n_positions)),
    )


def run_training_campaign(config: CampaignConfig, directory: Path | None, what: str) -> TrainingResult:
    """Run (or resume) one training campaign to its end and return what it learned and decided.

    Parameters
    ----------
    config
        From :func:`training_config`.
    directory
        Folder of the campaign store; None runs it in a temporary folder.
    what
        What the campaign is, the comment written above its stored configuration (after :data:`HEADER_MARK`).
    """
    header = _HEADER.format(what)
    with ExitStack() as stack:
        where = Path(stack.enter_context(tempfile.TemporaryDirectory())) / "c" if directory is None else directory
        campaign = stack.enter_context(open_or_init(where, config, header, "cs1"))
        messages = run_keeping_warnings(campaign)
        decisions = campaign.store.decisions()
        positions = np.array([d.position[0] for d in decisions])
        theta = np.array([campaign.store.trials(d.step)[-1].theta_after for d in decisions])
        gains = np.array([d.gain for d in decisions if d.gain is not None], dtype=float)
        n_candidates = campaign.candidates.shape[0]
        deltas = np.array([d.deltas for d in decisions if d.deltas is not None], dtype=float)
        deltas = deltas.reshape(-1, n_candidates)
    return TrainingResult(positions, theta, gains, deltas, messages, directory)
