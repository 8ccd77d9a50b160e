"""The snap-parameter GPs of the design study and the designs made with them, under CS1's hyperparameter policy.

CS1 (docs/cs1.md, 'What the study does') states the noise variance (the ILC estimate's variance
from the measurement noise, raised to the conditioning floor), fits σ_f and ℓ by marginal likelihood
on the equidistant grid's data, makes its MI design a priori with those hyperparameters, and keeps
them for the GP trained on the MI data. This module does the same for either kernel
(:func:`snap_kernel`) and either greedy design (:func:`design_positions`); CS1's designs are
a priori (all picks made before any datum of the design is learned), not sequential, and so are
these.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from sklearn.gaussian_process.kernels import Kernel

from gpff.campaign.kernel_spec import build_kernel
from gpff.cases.cs1.campaigns import kernel_spec
from gpff.cases.cs1.config import CS1Config
from gpff.cases.cs1.interpolation import fit_snap_model, floored_noise_variance
from gpff.cases.study.design.choices import DESIGNS, KERNEL_KINDS
from gpff.design import (
    a_priori_design,
    floored_measurement_cov,
    max_variance_design,
    nearest_candidates,
)
from gpff.gp import ParameterModel

__all__ = ["design_positions", "fit_snap_gp", "hyperparameters", "snap_kernel", "stated_noise_variance"]

Array = NDArray[np.float64]


def _check_kind(kind: str) -> str:
    if kind not in KERNEL_KINDS:
        raise ValueError(f"kernel must be one of {KERNEL_KINDS}, got {kind!r}")
    return kind


def snap_kernel(kind: str, signal_variance: float, length_scale: float, *, fixed: bool = False) -> Kernel:
    """The snap-parameter kernel ``kind`` on positions (n, 1) in m.

    ``"symmetric"``: CS1's reflective kernel, eq. (35) as printed (a
    :class:`gpff.kernels.ReflectiveSymmetric` about p = 0), built from CS1's one definition
    (:func:`gpff.cases.cs1.campaigns.kernel_spec`); ``"plain"``: its base kernel
    ``σ_f · exp(−(p − p')²/(2ℓ²))`` alone. ``fixed`` freezes σ_f ((kg s²)²) and ℓ (m); otherwise
    they may be fitted within scikit-learn's default bounds.
    """
    spec: dict[str, Any] = kernel_spec("reflective", signal_variance, length_scale, fixed=fixed)
    return build_kernel(spec if _check_kind(kind) == "symmetric" else spec["base"])


def stated_noise_variance(kind: str, values: Array, candidates: Array, ilc_variance: float) -> tuple[float, float]:
    """(σ², floor), (kg s²)²: the ILC estimate variance raised to the conditioning floor, as CS1 states it.

    The floor is :func:`gpff.design.minimum_noise_variance` of the prior variance on the candidates for
    the largest signal variance the fit may return (AutoBounds: 1e2 × mean(values²)), so it holds
    whatever σ_f the fit finds (the same rule as :func:`gpff.cases.cs1.interpolation.noise_variance`).

    Parameters
    ----------
    kind
        ``"symmetric"`` or ``"plain"``.
    values : ndarray, shape (n,)
        The snap-parameter data, kg s².
    candidates : ndarray, shape (n̄,)
        Design candidates, m.
    ilc_variance
        Variance of the ILC estimate of k_fs from the measurement noise, (kg s²)².
    """
    return floored_noise_variance(lambda sf, ls: snap_kernel(kind, sf, ls), values, candidates, ilc_variance)


def fit_snap_gp(
    config: CS1Config,
    kind: str,
    positions: Array,
    values: Array,
    noise: float,
    random_state: int,
    fixed_from: ParameterModel | None = None,
) -> ParameterModel:
    """GP of the snap parameter with the kernel ``kind`` (``"symmetric"`` or ``"plain"``): CS1's
    :func:`~gpff.cases.cs1.interpolation.fit_snap_model` (arguments, shapes and units there).
    """
    kernel_of = lambda sf, ls: snap_kernel(kind, sf, ls)  # noqa: E731
    return fit_snap_model(
        config, kernel_of, positions, np.asarray(values, dtype=float), noise, random_state, fixed_from
    )


def hyperparameters(model: ParameterModel) -> tuple[float, float]:
    """(σ_f in (kg s²)², ℓ in m) of a fitted snap GP of either kind."""
    kernel = model.kernels_[0]
    base = getattr(kernel, "kernel", kernel)  # the symmetric wrapper holds C · RBF as .kernel
    return float(base.k1.constant_value), float(base.k2.length_scale)


def design_positions(design: str, model: ParameterModel, candidates: Array, start: float, n_positions: int) -> Array:
    """The a priori greedy design ``design`` under ``model``'s hyperparameters, start first, shape (n_positions,), m.

    ``"mi"``: greedy mutual information (:func:`gpff.design.a_priori_design`, eq. 23–27);
    ``"max_variance"``: greedy maximum posterior variance (:func:`gpff.design.max_variance_design`)
    on the same floored measurement covariance. Both start from the candidate nearest ``start``
    (given, not chosen, as in CS1) and make ``n_positions − 1`` picks; the data values do not enter.
    """
    if design not in DESIGNS or design == "grid":
        raise ValueError(f"design must be 'max_variance' or 'mi', got {design!r}")
    cand = np.asarray(candidates, dtype=float)
    initial = nearest_candidates(cand, [float(start)])
    picks = int(n_positions) - 1
    if design == "mi":
        return np.asarray(a_priori_design(model, cand, picks, initial=initial).positions, dtype=float)
    cov = floored_measurement_cov(model, cand.reshape(-1, 1))
    return cand[max_variance_design(cov, picks, initial=initial).indices]
