"""The parameter model estimator: one independent GP per feedforward parameter (§III-B), and its fit.

Units: positions in m; estimates, means and standard deviations in each
parameter's own unit; variances and covariances in that unit squared.
"""

from __future__ import annotations

import json
import numbers
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process.kernels import Kernel

from gpff.gp._bounds import AutoBounds, _apply_auto_bounds, _default_kernel, noise_bounds
from gpff.gp._checks import MeanSpec, NoiseBounds, _as_estimates, _as_positions
from gpff.gp._data import RepeatedMeasurements, aggregate
from gpff.gp._io import model_from_dict, model_to_dict
from gpff.gp._likelihood import _factor, log_marginal_likelihood
from gpff.gp._optimise import optimise_hyperparameters
from gpff.gp._posterior import PosteriorMixin
from gpff.gp._spec import _ParameterSpec, parameter_specs
from gpff.validation import finite_array

#: The default ``auto_bounds`` rules (frozen, so one shared instance is safe).
_DEFAULT_AUTO_BOUNDS = AutoBounds()


def _distinct_positions(positions: NDArray) -> int:
    """Positions distinct by more than 1e-9 of the data's extent per axis (bit-level jitter is one position)."""
    scale = np.maximum(np.ptp(positions, axis=0), np.max(np.abs(positions), axis=0))
    scale = np.where(scale > 0.0, scale, 1.0)
    return int(np.unique(np.round(positions / (1e-9 * scale)), axis=0).shape[0])


def _warn_if_at_bound(noise: float, bounds: tuple[float, float] | None, col: int) -> None:
    """Warn when the fitted noise variance sits on one of its bounds (the data do not determine it)."""
    if bounds is None:
        return
    lo, hi = bounds
    side = "lower" if noise <= lo * (1 + 1e-6) else "upper" if noise >= hi * (1 - 1e-6) else None
    if side is not None:
        warnings.warn(
            f"parameter {col}: the fitted noise variance {noise:.3g} is at its {side} bound [{lo:.3g}, {hi:.3g}]; "
            "the data do not determine it. Give noise_variance (and noise_variance_bounds='fixed') or wider "
            "noise_variance_bounds.",
            ConvergenceWarning,
            stacklevel=5,
        )


class ParameterModel(PosteriorMixin, BaseEstimator):
    """Independent GPs, one per feedforward parameter, fitted to repeated estimates.

    The constructor only stores configuration; :meth:`fit` sets the trailing-
    underscore attributes.  Hyperparameters are found by maximising the exact
    repeated-measurement log marginal likelihood (L-BFGS-B in log space, seeded
    restarts), or fixed with ``optimizer=None``.  Prediction, sampling and the
    design's covariances come from :class:`~gpff.gp._posterior.PosteriorMixin`.

    Parameters
    ----------
    kernel : Kernel or sequence of Kernel, optional
        Prior covariance of each parameter (unit²): one kernel (cloned for every
        parameter) or one per parameter.  ``None``: SE-ARD
        ``ConstantKernel * RBF(length_scale=[ℓ_1, ..., ℓ_d])`` with bounds and
        initial values from ``auto_bounds`` (or its defaults).  Do not add a
        ``WhiteKernel``: the noise σ² is a separate hyperparameter.
    mean : {"zero", "constant"} or float, or a sequence of those per parameter
        Prior mean: zero; a constant estimated by maximum likelihood (profiled,
        μ̂ = 1ᵀΣ⁻¹ȳ / 1ᵀΣ⁻¹1); or a fixed value in the parameter's unit.
    noise_variance : float or sequence of float, optional
        Variance σ² of one estimate about the GP (unit²): the initial value when
        fitted, the value when fixed.  ``None``: pooled within-position variance
        SS / (N − n_u) if there are repeats, else 1e-2·v.  Required with
        ``optimizer=None``.
    noise_variance_bounds : "auto", "fixed" or (low, high), or a sequence per parameter
        "auto": ``auto_bounds.noise_variance`` × the noise scale (see :class:`AutoBounds`;
        the experiment designs raise σ² to their own floor themselves, see
        :data:`gpff.design.NOISE_FLOOR_RATIO`, so a small fitted σ² is kept as found);
        "fixed": keep ``noise_variance``; (low, high): absolute bounds in unit².
    auto_bounds : AutoBounds or None
        Replace the bounds of length scales (RBF/Matern/RationalQuadratic) and
        signal variances (ConstantKernel) by domain/data-derived ones (and clip
        their initial values into them); ``"fixed"`` bounds are kept.  ``None``:
        keep the kernel's own bounds.
    domain : array_like, shape (d, 2), optional
        Operating range [low, high] per axis in m, for the length-scale bounds;
        default: the range of the training positions.
    optimizer : "L-BFGS-B" or None
        ``None`` keeps the given hyperparameters (a-priori design, stated priors).
    n_restarts : int
        Random restarts (uniform in the log bounds) after the start from the
        initial hyperparameters.
    random_state : int
        Seed of the restarts (a fresh generator per ``fit``: fits are reproducible).
    min_unique_positions : int
        Fewest distinct positions from which hyperparameters are optimised; fewer
        raise ``ValueError`` (docs/method.md, 'Numerical facts': one or two positions cannot identify them;
        use ``optimizer=None`` with a stated prior for the first design steps).

    Attributes
    ----------
    n_parameters_ : int
        Number of parameters nθ.
    n_features_in_ : int
        Input dimension d.
    kernels_ : list of Kernel
        Fitted kernels, one per parameter.
    noise_variance_ : ndarray, shape (nθ,)
        Fitted noise variance σ_l² per parameter (unit²).
    prior_mean_ : ndarray, shape (nθ,)
        Constant prior mean used per parameter (unit).
    log_marginal_likelihood_ : ndarray, shape (nθ,)
        Exact log marginal likelihood of the raw estimates at the fitted values.
    hyperparameters_ : list of dict
        Per parameter: kernel hyperparameter name → value (as in
        ``kernel.hyperparameters``; lists for vectors), plus ``"noise_variance"``
        and ``"prior_mean"``.
    positions_ : ndarray, shape (N, d)
        Training positions in m.
    estimates_ : ndarray, shape (N, nθ)
        Training estimates.
    data_ : RepeatedMeasurements
        Their sufficient statistics per unique position.
    optima_ : list of ndarray, shape (n_starts, n_x) each
        Per parameter: the optimum of every start of the hyperparameter search, in start order, as
        x = [kernel.theta, log σ²] (log space; σ² left out when fixed); the ``warm_start`` of a later
        fit. Shape (0, 0) with ``optimizer=None``.
    """

    def __init__(
        self,
        kernel: Kernel | Sequence[Kernel] | None = None,
        *,
        mean: MeanSpec | Sequence[MeanSpec] = "zero",
        noise_variance: float | Sequence[float] | None = None,
        noise_variance_bounds: NoiseBounds | Sequence[NoiseBounds] = "auto",
        auto_bounds: AutoBounds | None = _DEFAULT_AUTO_BOUNDS,
        domain: ArrayLike | None = None,
        optimizer: Literal["L-BFGS-B"] | None = "L-BFGS-B",
        n_restarts: int = 5,
        random_state: int = 0,
        min_unique_positions: int = 3,
    ) -> None:
        self.kernel = kernel
        self.mean = mean
        self.noise_variance = noise_variance
        self.noise_variance_bounds = noise_variance_bounds
        self.auto_bounds = auto_bounds
        self.domain = domain
        self.optimizer = optimizer
        self.n_restarts = n_restarts
        self.random_state = random_state
        self.min_unique_positions = min_unique_positions

    # ------------------------------------------------------------------ configuration
    def _check_config(self) -> None:
        if self.optimizer not in ("L-BFGS-B", None):
            raise ValueError(f"optimizer must be 'L-BFGS-B' or None, got {self.optimizer!r}")
        for name in ("n_restarts", "random_state", "min_unique_positions"):
            value = getattr(self, name)
            if not isinstance(value, numbers.Integral) or isinstance(value, bool) or value < 0:
                raise ValueError(f"{name} must be a non-negative int, got {value!r}")
        if self.min_unique_positions < 1:
            raise ValueError(f"min_unique_positions must be >= 1, got {self.min_unique_positions}")
        if self.auto_bounds is not None and not isinstance(self.auto_bounds, AutoBounds):
            raise ValueError(f"auto_bounds must be an AutoBounds or None, got {type(self.auto_bounds).__name__}")

    def _widths(self, X: NDArray) -> NDArray[np.float64]:
        d = X.shape[1]
        if self.domain is not None:
            dom = finite_array(self.domain, "domain", ndim=(1, 2)).reshape(-1, 2)
            if dom.shape != (d, 2) or np.any(dom[:, 1] <= dom[:, 0]):
                raise ValueError(f"domain must have shape ({d}, 2) with low < high per axis, got {dom.tolist()}")
            return dom[:, 1] - dom[:, 0]
        widths = np.ptp(X, axis=0)
        if widths.max() <= 0.0:
            raise ValueError("all positions coincide, so the domain width is unknown; pass domain=[[low, high], ...]")
        return np.where(widths > 0.0, widths, widths.max())

    # ------------------------------------------------------------------ fit
    def fit(
        self,
        positions: ArrayLike,
        estimates: ArrayLike,
        *,
        warm_start: Sequence[ArrayLike] | None = None,
        refine: bool = True,
    ) -> ParameterModel:
        """Fit one GP per parameter column.

        Parameters
        ----------
        positions : array_like, shape (N, d) or (N,) for d = 1
            Positions of the estimates in m; repeats are expected.
        estimates : array_like, shape (N, nθ) or (N,) for nθ = 1
            Parameter estimates, each column in its parameter's unit.
        warm_start : sequence of array_like, shape (n_starts, n_x) each, optional
            Per parameter, the points the hyperparameter search starts from instead of the initial
            hyperparameters and the ``n_restarts`` random points: e.g. ``optima_`` of a fit of the same
            configuration on data that changed little since (each start continues its own optimum, in
            a few iterations). The result is still the best LML optimum the starts converge to, but
            the starts need not find the optimum a full search finds (a basin no start tracks);
            whether they may is the caller's decision.
        refine : bool
            With ``warm_start``: False runs no search and takes the best of the starts as they are,
            e.g. the ``optima_`` of a fit of the same configuration on the same data, whose result it
            then is, bit for bit (:mod:`gpff.campaign.refit`).

        Returns
        -------
        self
        """
        self._check_config()
        X = _as_positions(positions, "positions")
        Y = _as_estimates(estimates, X.shape[0], "estimates")
        return self._fit(X, Y, aggregate(X, Y), warm_start, refine)

    def fit_statistics(
        self, data: RepeatedMeasurements, *, warm_start: Sequence[ArrayLike] | None = None, refine: bool = True
    ) -> ParameterModel:
        """Fit from the sufficient statistics of the estimates instead of the estimates themselves.

        The likelihood, the hyperparameters and the posterior depend on the data only through ``data``
        (means, counts, within-position sum of squares): the result is that of :meth:`fit` on the raw
        estimates ``data`` summarises, at the cost of n_u positions, not N estimates. The raw estimates
        are not at hand, so ``positions_`` and ``estimates_`` hold each unique position and its mean
        repeated ``counts`` times (N rows, in the order of ``data.positions``).

        Parameters
        ----------
        data : RepeatedMeasurements
            Unique positions (n_u, d) in m, means (n_u, nθ), counts (n_u,), sum of squares (nθ,) and
            ``inverse`` (N,), e.g. ``numpy.repeat(numpy.arange(n_u), counts)``.
        warm_start : sequence of array_like, optional
            As in :meth:`fit`.
        refine : bool
            As in :meth:`fit`.

        Returns
        -------
        self
        """
        self._check_config()
        X = _as_positions(data.positions, "data.positions")
        means = _as_estimates(data.means, X.shape[0], "data.means")
        counts = np.asarray(data.counts)
        if counts.shape != (X.shape[0],) or np.any(counts < 1):
            raise ValueError(f"data.counts must be {X.shape[0]} positive integers, got shape {counts.shape}")
        ss = np.asarray(data.sum_squares, dtype=float)
        if ss.shape != (means.shape[1],) or not np.all(np.isfinite(ss)) or np.any(ss < 0):
            raise ValueError(f"data.sum_squares must be {means.shape[1]} finite values >= 0, got {ss.tolist()}")
        inverse = np.asarray(data.inverse, dtype=np.int64)
        return self._fit(X[inverse], means[inverse], data, warm_start, refine)

    def _fit(
        self,
        X: NDArray,
        Y: NDArray,
        data: RepeatedMeasurements,
        warm_start: Sequence[ArrayLike] | None = None,
        refine: bool = True,
    ) -> ParameterModel:
        """Fit on raw data (N rows) summarised by ``data``."""
        specs = parameter_specs(self.kernel, self.mean, self.noise_variance, self.noise_variance_bounds, Y.shape[1])
        if warm_start is not None and len(warm_start) != len(specs):
            raise ValueError(
                f"warm_start must hold one array of starts per parameter ({len(specs)}), got {len(warm_start)}"
            )
        distinct = _distinct_positions(data.positions)
        if self.optimizer is not None and distinct < self.min_unique_positions:
            raise ValueError(
                f"only {distinct} distinct position(s) but min_unique_positions={self.min_unique_positions}: "
                "hyperparameters cannot be identified; fix them (optimizer=None with kernel and noise_variance)"
            )
        if self.optimizer is None:
            if any(sp.kernel is None for sp in specs):
                raise ValueError("optimizer=None keeps hyperparameters fixed, so pass an explicit kernel")
            if any(sp.noise is None for sp in specs):
                raise ValueError("optimizer=None keeps hyperparameters fixed, so pass noise_variance")
        rng = np.random.default_rng(self.random_state)
        fitted = [
            self._fit_parameter(
                sp, X, data, col, rng, None if warm_start is None else np.asarray(warm_start[col]), refine
            )
            for col, sp in enumerate(specs)
        ]
        kernels = [k for k, _, _, _ in fitted]
        noise = np.array([s2 for _, s2, _, _ in fitted])
        self._set_state(X, Y, data, kernels, noise, np.array([mu for _, _, mu, _ in fitted]))
        self.optima_ = [opt for _, _, _, opt in fitted]
        self.log_marginal_likelihood_ = np.array(
            [log_marginal_likelihood(k, data, noise[c], specs[c].fixed_mean, column=c) for c, k in enumerate(kernels)]
        )
        return self

    def _fit_parameter(
        self,
        spec: _ParameterSpec,
        X: NDArray,
        data: RepeatedMeasurements,
        col: int,
        rng: np.random.Generator,
        warm_start: NDArray | None = None,
        refine: bool = True,
    ) -> tuple[Kernel, float, float, NDArray[np.float64]]:
        """Hyperparameters of one GP: (kernel, noise variance, prior mean used, optima of the search's starts)."""
        kernel: Kernel
        noise: float
        optima = np.zeros((0, 0))
        if self.optimizer is None:
            if spec.kernel is None or spec.noise is None:  # fit() refuses this before any work
                raise ValueError("optimizer=None keeps hyperparameters fixed, so pass kernel and noise_variance")
            kernel, noise = spec.kernel, float(spec.noise)
        else:
            var = spec.data_scale(data, col)
            rules = self.auto_bounds or AutoBounds()
            if spec.kernel is None:
                kernel = _default_kernel(self._widths(X), var, rules)
            else:
                kernel = spec.kernel
                if self.auto_bounds is not None:
                    _apply_auto_bounds(kernel, self._widths(X), var, rules)
            noise_lohi = noise_bounds(spec.noise_bounds, spec.noise, spec.noise_scale(data, col), rules)
            start = spec.noise
            if start is None:
                dof, ss = data.n_total - data.n_unique, float(data.sum_squares[col])
                start = ss / dof if dof > 0 and ss > 0 else 1e-2 * var
            if noise_lohi is not None:
                start = float(np.clip(start, *noise_lohi))
            kernel, noise, optima = optimise_hyperparameters(
                kernel, float(start), noise_lohi, data, col, spec.fixed_mean, rng, self.n_restarts, warm_start, refine
            )
            _warn_if_at_bound(noise, noise_lohi, col)
        f = _factor(kernel(data.positions), data.counts.astype(float), data.means[:, col], noise, spec.fixed_mean)
        return kernel, noise, f.mean, optima

    def _set_state(
        self,
        X: NDArray,
        Y: NDArray,
        data: RepeatedMeasurements,
        kernels: list[Kernel],
        noise: NDArray,
        mean: NDArray,
    ) -> None:
        """Store the fitted state and the factors used by predict (shared by fit and load)."""
        self.positions_, self.estimates_, self.data_ = X, Y, data
        self.n_parameters_, self.n_features_in_ = Y.shape[1], X.shape[1]
        self.kernels_, self.noise_variance_, self.prior_mean_ = kernels, noise, mean
        m = data.counts.astype(float)
        self._factors = [
            _factor(k(data.positions), m, data.means[:, c], float(noise[c]), float(mean[c]))
            for c, k in enumerate(kernels)
        ]
        self.hyperparameters_ = [self._readable(c) for c in range(len(kernels))]

    def _readable(self, col: int) -> dict[str, float | list[float]]:
        k = self.kernels_[col]
        params = k.get_params(deep=True)
        out: dict[str, float | list[float]] = {}
        for h in k.hyperparameters:
            value = np.asarray(params[h.name], dtype=float)
            out[h.name] = value.tolist() if value.ndim else float(value)
        out["noise_variance"] = float(self.noise_variance_[col])
        out["prior_mean"] = float(self.prior_mean_[col])
        return out

    # ------------------------------------------------------------------ ILC data and figures
    def fit_histories(self, histories: Sequence[Any], first: int, last: int | None = None) -> ParameterModel:
        """Fit to θ after trials ``first … last`` (1-based, inclusive) of ILC runs (``ILCHistory``).

        Same as ``fit(*gpff.ilc.training_data(histories, first, last))``; returns self.
        """
        from gpff.ilc.estimator import training_data

        return self.fit(*training_data(histories, first, last))

    def plot(self, lower: float | None = None, upper: float | None = None, n_points: int = 201, **kwargs: Any):
        """Posterior mean ± 2σ of each parameter on ``n_points`` positions in [lower, upper] m, with the data.

        1-D models; ``lower``/``upper`` default to the data's range. Keywords
        ``parameters``, ``names`` (labels, e.g. ``basis.names``) and ``ax`` as
        :meth:`plot_over`. Returns one matplotlib ``Axes`` per parameter.
        """
        from gpff.gp._plot import plot_range

        return plot_range(self, lower, upper, n_points, **kwargs)

    def plot_over(self, positions: ArrayLike, **kwargs: Any):
        """Posterior mean ± 2σ of each parameter at ``positions`` (n,) or (n, d) m, with the data (d = 1).

        Keywords: ``along`` (the coordinate on the x axis, required for d > 1),
        ``parameters`` (indices to draw), ``names`` (labels), ``ax`` (axes to
        draw into). Returns one matplotlib ``Axes`` per drawn parameter.
        """
        from gpff.gp._plot import plot_over

        return plot_over(self, positions, **kwargs)

    # ------------------------------------------------------------------ persistence
    def to_dict(self, registry: Any = None) -> dict[str, Any]:
        """JSON-compatible description: configuration and, if fitted, hyperparameters and data.

        ``registry``: the kernel types to write (a :class:`gpff.kernel_registry.KernelRegistry`; default gpff's).
        """
        return model_to_dict(self, registry)

    def to_json(self, registry: Any = None, **json_kwargs: Any) -> str:
        """Strict JSON text of :meth:`to_dict` (no pickle)."""
        return json.dumps(self.to_dict(registry), allow_nan=False, **json_kwargs)

    def save(self, path: str | Path, registry: Any = None) -> None:
        """Write :meth:`to_json` to ``path`` (UTF-8)."""
        Path(path).write_text(self.to_json(registry, indent=1), encoding="utf-8")

    @classmethod
    def from_dict(cls, data: dict[str, Any], registry: Any = None) -> ParameterModel:
        """Rebuild a model from :meth:`to_dict`; a fitted one predicts bit for bit as before.

        ``registry``: the kernel types to read (a :class:`gpff.kernel_registry.KernelRegistry`; default gpff's).
        """
        return model_from_dict(cls, data, registry)

    @classmethod
    def from_json(cls, text: str, registry: Any = None) -> ParameterModel:
        """Inverse of :meth:`to_json`."""
        return cls.from_dict(json.loads(text), registry)

    @classmethod
    def load(cls, path: str | Path, registry: Any = None) -> ParameterModel:
        """Read a model written by :meth:`save`."""
        return cls.from_json(Path(path).read_text(encoding="utf-8"), registry)
