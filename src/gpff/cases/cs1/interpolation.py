"""CS1 interpolation and design: the snap-parameter GP, and the a priori MI design its MI campaign makes.

Hyperparameters from four positions (docs/method.md, 'Numerical facts': few positions cannot identify
them) are handled by stating, not tuning:

* the prior mean is zero and the kernel's signal variance σ_f and length scale ℓ
  are fitted by maximum marginal likelihood within scikit-learn-style bounds
  derived from the data scale v = mean(y²) and the beam length
  (:class:`~gpff.gp.AutoBounds`: σ_f ∈ [1e-3 v, 1e2 v], ℓ ∈ [L/100, 10 L]);
* the noise variance is *fixed*: the variance of θ_fs after the last trial
  caused by the measurement noise (:func:`ilc_estimate_covariance`, exact for
  this linear learning law), raised to the conditioning floor
  σ² ≥ 1e-6 · (largest prior variance any admissible σ_f gives on P̄) of
  docs/method.md, 'Numerical facts' when it is smaller (it is, by orders of magnitude, at 1 nm noise).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from sklearn.gaussian_process.kernels import Kernel

from gpff.campaign.kernel_spec import build_kernel
from gpff.cases.cs1.campaigns import TrainingResult, kernel_spec
from gpff.cases.cs1.config import CS1Config
from gpff.cases.cs1.setup import Setup
from gpff.design import minimum_noise_variance
from gpff.gp import AutoBounds, ParameterModel
from gpff.loop import ClosedLoop

__all__ = [
    "KernelStudy",
    "design_and_fit",
    "fit_snap_gp",
    "ilc_estimate_covariance",
    "noise_variance",
    "symmetric_kernel",
]

Array = NDArray[np.float64]


def ilc_estimate_covariance(setup: Setup, loop: ClosedLoop, noise_std: float, n_trials: int) -> Array:
    """Covariance of θ after ``n_trials`` ILCBF trials caused by white measurement noise.

    With W_e = I, W_f = 0 the update is ``θ_{j+1} = θ_j + P e_j``, P = J_m⁺ (the
    model's pseudo-inverse), and ``e_j = S r − J θ_j − S v_j`` with the true
    loop, so the noise part obeys ``n_{j+1} = (I − P J) n_j − P S v_j`` and

        Cov_{j+1} = M Cov_j Mᵀ + σ_v² (P S)(P S)ᵀ,   M = I − P J,   Cov_0 = 0.

    ``P S`` is formed without an N × N matrix: S from zero state is a lower
    triangular Toeplitz matrix T, and ``Tᵀ = E T E`` (E reverses time), so
    ``(P S)ᵀ = E S E Pᵀ`` is the sensitivity applied to the time-reversed rows of P.

    Parameters
    ----------
    setup
        Provides Ψ (N, nθ) and the model loop.
    loop
        True loop at the position.
    noise_std
        σ_v, m.
    n_trials
        Number of trials (updates).

    Returns
    -------
    ndarray, shape (nθ, nθ)
        In the parameters' units squared.
    """
    pinv = setup.model_pinv  # (nθ, N)
    m = np.eye(pinv.shape[0]) - pinv @ loop.process_sensitivity(setup.psi)
    ps = loop.sensitivity(pinv[:, ::-1].T).T[:, ::-1]  # (nθ, N) = P S
    q = noise_std**2 * ps @ ps.T
    cov = np.zeros_like(q)
    for _ in range(n_trials):
        cov = m @ cov @ m.T + q
    return 0.5 * (cov + cov.T)


def symmetric_kernel(name: str, signal_variance: float = 1.0, length_scale: float = 0.1) -> Kernel:
    """The symmetric prior ``name`` about p = 0, built from its one definition, :func:`kernel_spec`.

    Base kernel ``σ_f · exp(−(p − p')²/(2ℓ²))`` (ConstantKernel × RBF) on positions (n, 1) in m, σ_f and ℓ
    free within scikit-learn's default bounds.
    """
    return build_kernel(kernel_spec(name, signal_variance, length_scale, fixed=False))


def noise_variance(name: str, values: Array, candidates: Array, ilc_variance: float) -> tuple[float, float]:
    """(σ², floor) for the symmetric kernel ``name``: :func:`floored_noise_variance`."""
    return floored_noise_variance(lambda sf, ls: symmetric_kernel(name, sf, ls), values, candidates, ilc_variance)


def floored_noise_variance(
    kernel_of: Callable[[float, float], Kernel], values: Array, candidates: Array, ilc_variance: float
) -> tuple[float, float]:
    """(σ², floor): the ILC noise variance raised to the conditioning floor.

    The floor is the designs' :func:`~gpff.design.minimum_noise_variance` of the prior variance on the candidates
    for the largest admissible signal variance (AutoBounds: 1e2 × data scale), so
    it holds for every σ_f the fit may return.

    Parameters
    ----------
    kernel_of
        ``(σ_f, ℓ) → kernel`` of the snap parameter's prior.
    values : ndarray, shape (n,)
        The snap-parameter data, kg s².
    candidates : ndarray, shape (n̄,)
        Design candidates, m.
    ilc_variance
        Variance of the ILC estimate from the measurement noise, (kg s²)².
    """
    scale = float(np.mean(np.square(values))) or 1.0
    top = AutoBounds().signal_variance[1] * scale
    prior = kernel_of(top, 0.1).diag(np.asarray(candidates, dtype=float).reshape(-1, 1))
    floor = minimum_noise_variance(prior)
    return max(float(ilc_variance), floor), floor


def fit_snap_gp(
    config: CS1Config,
    name: str,
    positions: Array,
    values: Array,
    noise: float,
    fixed_from: ParameterModel | None = None,
) -> ParameterModel:
    """GP of the snap parameter with the symmetric kernel ``name``: :func:`fit_snap_model` (CS1's optimiser seed)."""
    kernel_of = lambda sf, ls: symmetric_kernel(name, sf, ls)  # noqa: E731
    return fit_snap_model(config, kernel_of, positions, values, noise, config.gp_random_state, fixed_from)


def fit_snap_model(
    config: CS1Config,
    kernel_of: Callable[[float, float], Kernel],
    positions: Array,
    values: Array,
    noise: float,
    random_state: int,
    fixed_from: ParameterModel | None = None,
) -> ParameterModel:
    """GP of the snap parameter: fitted by marginal likelihood, or with ``fixed_from``'s hyperparameters.

    Parameters
    ----------
    config
        Supplies the domain, the initial length scale and the number of restarts.
    kernel_of
        ``(σ_f, ℓ) → kernel`` of the prior (its hyperparameters free).
    positions : ndarray, shape (n,)
        Training positions, m.
    values : ndarray, shape (n,)
        Snap-parameter estimates, kg s².
    noise
        Fixed noise variance σ², (kg s²)².
    random_state
        Seed of the optimiser's random restarts.
    fixed_from
        A fitted model whose kernel is kept (no optimisation).
    """
    x = np.asarray(positions, dtype=float).reshape(-1, 1)
    if fixed_from is not None:
        model = ParameterModel(fixed_from.kernels_[0], mean="zero", noise_variance=noise, optimizer=None)
        return model.fit(x, values)
    scale = float(np.mean(np.square(values))) or 1.0
    model = ParameterModel(
        kernel_of(scale, config.length_scale_init),
        mean="zero",
        noise_variance=noise,
        noise_variance_bounds="fixed",
        auto_bounds=AutoBounds(),
        domain=[list(config.beam.domain)],
        n_restarts=config.gp_restarts,
        random_state=int(random_state),
    )
    return model.fit(x, values)


@dataclass(frozen=True)
class KernelStudy:
    """Grid GP, a priori MI design and GP with MI for one kernel.

    Attributes
    ----------
    name : str
    noise_variance, noise_floor : float
        σ² used and its conditioning floor, (kg s²)².
    grid_model, mi_model : ParameterModel
        Fitted on the grid data / on the MI data.
    mi_positions : ndarray, shape (n_positions,)
        The MI campaign's design in the order chosen (start first), m.
    gains : ndarray, shape (n_positions − 1,)
        ½ ln δ of each pick, nats (the campaign's decisions).
    deltas : ndarray, shape (n_positions − 1, n̄)
        δ(p) over the candidates before each pick (NaN at selected ones).
    warnings : tuple of str
        Warnings the MI campaign raised while it decided and learned (the design's numerical
        guards), verbatim, each once.
    """

    name: str
    noise_variance: float
    noise_floor: float
    grid_model: ParameterModel
    mi_model: ParameterModel
    mi_positions: Array
    gains: Array
    deltas: Array
    warnings: tuple[str, ...]


def design_and_fit(
    config: CS1Config,
    name: str,
    grid_values: Array,
    ilc_variance: float,
    learn: Callable[[str, ParameterModel, float], TrainingResult],
    snap: int,
) -> KernelStudy:
    """Fit the grid GP; the MI campaign designs with it as prior and learns at its picks; fit the GP with MI.

    The design is the MI campaign's own: its decisions (positions, gains, δ, and the warnings
    raised while it decided) are the study's MI design; nothing here designs again.

    Parameters
    ----------
    config
        The study configuration (grid, candidates, refit flag).
    name
        Kernel name.
    grid_values : ndarray, shape (n_positions,)
        θ_fs after the last trial at the grid positions, kg s².
    ilc_variance
        Variance of θ_fs from the measurement noise, (kg s²)².
    learn
        Callable ``(name, grid_model, σ²) → TrainingResult``: the a priori MI training campaign
        whose snap GP has the grid model's hyperparameters and noise variance σ².
    snap
        Column of the snap parameter in the campaign's θ.
    """
    grid = np.asarray(config.grid, dtype=float)
    noise, floor = noise_variance(name, grid_values, config.candidates, ilc_variance)
    grid_model = fit_snap_gp(config, name, grid, grid_values, noise)
    mi = learn(name, grid_model, noise)
    picks, values = mi.positions, np.asarray(mi.theta[:, snap], dtype=float)
    fixed = None if config.refit_mi_hyperparameters else grid_model
    mi_noise = noise if fixed is not None else noise_variance(name, values, config.candidates, ilc_variance)[0]
    mi_model = fit_snap_gp(config, name, picks, values, mi_noise, fixed_from=fixed)
    return KernelStudy(name, noise, floor, grid_model, mi_model, picks, mi.gains, mi.deltas, mi.warnings)
