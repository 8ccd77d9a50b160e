"""Parameter models: one independent Gaussian process per feedforward parameter (§III-B).

Each feedforward parameter θ_l is modelled as ``g_l(p) ~ GP(μ_l, k_l(p, p'))`` and
observed as ``y = g_l(p) + ε``, ``ε ~ N(0, σ_l²)``.  Several estimates at one position
are the normal case (CS2: 8 per position), so the data are reduced to sufficient
statistics per unique position -- means ȳ_u, counts m_u, within-position sum of
squares SS -- and the *exact* log marginal likelihood of the raw data is evaluated
from them:

    log N(ȳ | μ1, K_uu + σ² diag(1/m)) − (N − n_u)/2·log(2πσ²) − ½ Σ log m_u − SS/(2σ²).

Posterior mean and covariance (eq. 15–16) follow from the same reduction (ȳ with
noise variance σ²/m_u is sufficient for g at the unique positions).  scikit-learn's
``GaussianProcessRegressor`` has neither the aggregation nor a per-datum noise with
a fitted scale, hence the hand-written likelihood and gradient here; kernels and
their gradients are scikit-learn's.

Units: positions in m; estimates, means and standard deviations in each
parameter's own unit; variances and covariances in that unit squared.
"""

from __future__ import annotations

from gpff.gp._bounds import AutoBounds
from gpff.gp._data import RepeatedMeasurements, aggregate
from gpff.gp._likelihood import log_marginal_likelihood
from gpff.gp._parameter_model import ParameterModel
from gpff.validation import MAX_ABS_ESTIMATE

__all__ = [
    "AutoBounds",
    "MAX_ABS_ESTIMATE",
    "ParameterModel",
    "RepeatedMeasurements",
    "aggregate",
    "log_marginal_likelihood",
]
