"""Feedforward for any motion task from a learned θ(p): f = K_mfc(p) · Ψ(r) θ(p) (eq. 5-7, 31; docs/deployment.md).

:class:`PositionDependentFeedforward` joins a fitted parameter model (a
:class:`gpff.gp.ParameterModel`, or the evaluator of a JSON export,
:func:`gpff.export.load_json`), the :class:`gpff.basis.Basis` the parameters
belong to, and optionally the motor-constant ratio K_mfc(p). It gives the
feedforward of a new reference

- at a *frozen* position (:meth:`~PositionDependentFeedforward.signal`): θ is
  evaluated once, at the start, the middle or the end of the move, or at a
  position given explicitly -- the article's assumption that a move stays near one
  position (§II);
- *along the trajectory* (:meth:`~PositionDependentFeedforward.along_trajectory`):
  θ(p(t)) sample by sample, for long strokes whose position changes during the
  move (beyond the article);

and its uncertainty, at a frozen position or along the trajectory (``at="along"``): f at
θ̄ ± k·σ and the pointwise standard deviation of f
(:meth:`~PositionDependentFeedforward.bounds`), feedforward signals from joint posterior
samples of θ (:meth:`~PositionDependentFeedforward.samples`) and a square-root factor of
the covariance of f (:meth:`~PositionDependentFeedforward.covariance_factor`), which a loop
model turns into the error envelope of the task (:func:`gpff.envelope.error_envelope`).

**Along the trajectory, jointly.** θ(p(t)) at the positions a move visits is one draw of the
parameter GPs over all of them: samples are drawn from the joint posterior over the move's
distinct positions, exactly when there are at most ``max_positions`` of them (default 256).
A long move visits far more (every sample of a stroke is a new position); then the joint draw
is made at ``max_positions`` knots along the path -- its corners (where the motion reverses or
turns by more than 45°) and points equally spaced in arc length -- and the deviation from the
mean is interpolated linearly in arc length between knots, each sample's deviation scaled to the
exact posterior std there (the mean θ̄(p(t)) and the pointwise std are exact at every sample). The
correlations this implies differ from the exact ones by the interpolation error, small when the knot
spacing is small against the kernels' length scales (in the tests, knots every 8.7 mm against
ℓ = 80 mm: 3e-5 of the largest variance of f; it grows with the arc length per knot, e.g. on a
path of many strokes); it costs one eigendecomposition
of ``max_positions`` × ``max_positions`` per parameter instead of N × N.

**Reference axes and position axes.** A reference is the motion relative to an
operating position (as in a trial request): during the move the position is
``p(t) = position + M r(t)``, where ``M`` maps reference axis a onto position axis
``position_axes[a]`` (``None``: that reference axis does not move any position
axis). The default maps reference axis a onto position axis a for every a < d, so
for CS1's beam (one reference axis, one position axis) ``p(t) = position + r(t)``,
and for a two-axis stage with an (x, y) domain the x and y motions move p_x and p_y.
Position axes no reference axis moves keep their coordinate.

Units: positions in m, references in m, time in s, forces in N, each θ_l in its
basis column's unit (:attr:`gpff.basis.Basis.units`).
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from threadpoolctl import threadpool_limits

from gpff.basis import Basis, sample_reference
from gpff.basis._reference import Reference
from gpff.validation import finite_array, positive_scalar

__all__ = ["FeedforwardBand", "PositionDependentFeedforward"]

#: Default number of positions of the joint posterior draw along a trajectory (see the module docstring).
MAX_PATH_POSITIONS = 256

Array = NDArray[np.float64]

#: Where along the move θ is taken: frozen at the move's first or last sample, the middle of the stroke or an
#: explicit position (d,) in m; or ``"along"``: at p(t), sample by sample (not a frozen position).
At = Literal["start", "middle", "end", "along"] | ArrayLike


@dataclass(frozen=True)
class FeedforwardBand:
    """The feedforward of a task with its uncertainty (:meth:`PositionDependentFeedforward.bounds`).

    Attributes
    ----------
    mean : ndarray, shape (N,) or (N, n_axes)
        f at the posterior mean θ̄, N.
    lower, upper : ndarray, shape (N,) or (N, n_axes)
        f at θ̄ − k·σ and at θ̄ + k·σ (every parameter shifted by k of its own posterior std), N.
    std : ndarray, shape (N,) or (N, n_axes)
        Pointwise posterior standard deviation of f, ``sqrt(Σ_l (K_mfc Ψ_l σ_l)²)`` (the parameter GPs are
        independent), N; ``mean ± k·std`` is the pointwise k-σ band.
    position : ndarray, shape (d,) frozen, (N, d) along the trajectory
        The position θ was evaluated at (at each sample), m.
    theta, theta_std : ndarray, shape (nθ,) frozen, (N, nθ) along the trajectory
        θ̄ and σ there, each in its parameter's unit.
    k : float
        The multiple of σ.
    """

    mean: Array
    lower: Array
    upper: Array
    std: Array
    position: Array
    theta: Array
    theta_std: Array
    k: float


def _unit_kmfc(positions: Array, n_axes: int) -> Array:
    return np.ones(positions.shape[:-1] + (n_axes,))


@dataclass(frozen=True, eq=False)
class PositionDependentFeedforward:
    """f = K_mfc(p) · Ψ(r) θ(p) for any reference r, from a fitted parameter model.

    Parameters
    ----------
    model
        A fitted :class:`gpff.gp.ParameterModel` (or an object with its ``predict(positions,
        return_std=..., return_cov=...)``, ``n_parameters_`` and ``n_features_in_``, such as
        :class:`gpff.export.ExportedModel`), one GP per basis column.
    basis
        The basis the parameters belong to (nθ columns, n_axes force channels).
    k_mfc
        Motor-constant ratio K_mfc(p): a callable mapping positions (..., d) in m to (..., n_axes)
        ratios (N/A per N/A, dimensionless) that scale each force channel; None: 1 (the parameters
        as learned already include it, as in a campaign).
    domain
        Operating range (d, 2) [low, high] per position axis, m; positions outside are refused.
        None: not checked.
    ts
        Sampling time of sampled references, s (a campaign's ``reference.ts``); a reference's own
        sampling time must equal it. None: give ``ts=`` to every call with a sampled reference.
    position_axes
        For each reference axis, the position axis it moves (or None); see the module docstring.
        Default: reference axis a moves position axis a for a < d.
    campaign_id
        The campaign the model was learned in (metadata for exports), or None.
    """

    model: Any
    basis: Basis
    k_mfc: Callable[[Array], ArrayLike] | None = None
    domain: ArrayLike | None = None
    ts: float | None = None
    position_axes: Sequence[int | None] | None = None
    campaign_id: str | None = None
    _domain: Array | None = field(init=False, repr=False)
    _map: tuple[int | None, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not hasattr(self.model, "predict") or not hasattr(self.model, "n_parameters_"):
            raise ValueError(
                "model must be a fitted gpff.gp.ParameterModel (call fit first) or a gpff.export.ExportedModel"
            )
        if not isinstance(self.basis, Basis):
            raise ValueError(f"basis must be a gpff.basis.Basis, got {type(self.basis).__name__}")
        if int(self.model.n_parameters_) != self.basis.n_parameters:
            raise ValueError(
                f"the model has {self.model.n_parameters_} parameter GPs but the basis has "
                f"{self.basis.n_parameters} columns; give the basis the parameters were learned with"
            )
        d = self.dim
        dom = None
        if self.domain is not None:
            dom = finite_array(self.domain, "domain", ndim=(1, 2)).reshape(-1, 2)
            if dom.shape != (d, 2) or np.any(dom[:, 1] <= dom[:, 0]):
                raise ValueError(f"domain must have shape ({d}, 2) with low < high per axis, got {dom.tolist()}")
        object.__setattr__(self, "_domain", dom)
        if self.ts is not None:
            object.__setattr__(self, "ts", positive_scalar(self.ts, "ts"))
        if self.k_mfc is not None and not callable(self.k_mfc):
            raise ValueError("k_mfc must be a callable (..., d) m -> (..., n_axes) ratio, or None for 1")
        object.__setattr__(self, "_map", self._axes_map())

    def _axes_map(self) -> tuple[int | None, ...]:
        n_ref, d = self.basis.axes, self.dim
        if self.position_axes is None:
            return tuple(a if a < d else None for a in range(n_ref))
        mapping = tuple(self.position_axes)
        if len(mapping) != n_ref:
            raise ValueError(f"position_axes needs one entry per reference axis ({n_ref}), got {list(mapping)}")
        used = [m for m in mapping if m is not None]
        for m in used:
            if isinstance(m, bool) or not isinstance(m, numbers.Integral) or not 0 <= m < d:
                raise ValueError(f"position_axes entries must be position axis indices in [0, {d}) or None, got {m!r}")
        if len(set(used)) != len(used):
            raise ValueError(f"position_axes maps two reference axes onto one position axis: {list(mapping)}")
        return tuple(None if m is None else int(m) for m in mapping)

    # ------------------------------------------------------------------ metadata
    @property
    def dim(self) -> int:
        """Number of position axes d."""
        return int(self.model.n_features_in_)

    @property
    def n_parameters(self) -> int:
        """Number of parameters nθ."""
        return self.basis.n_parameters

    @property
    def n_axes(self) -> int:
        """Number of force channels (and reference axes)."""
        return self.basis.axes

    @property
    def operating_range(self) -> Array | None:
        """The domain (d, 2) in m, or None."""
        return None if self._domain is None else self._domain.copy()

    # ------------------------------------------------------------------ positions
    def check_positions(self, positions: ArrayLike, what: str = "position") -> Array:
        """Positions as (n, d) m, finite and inside the domain (ValueError naming the first one outside)."""
        P = finite_array(positions, what, ndim=(0, 1, 2))
        d = self.dim
        if P.ndim < 2:
            P = P.reshape(1, -1) if P.ndim == 1 and P.size == d else P.reshape(-1, 1) if d == 1 else P
        if P.ndim != 2 or P.shape[1] != d:
            raise ValueError(f"{what} must have {d} coordinate(s) per position (m), got shape {np.shape(positions)}")
        if self._domain is not None:
            lo, hi = self._domain[:, 0], self._domain[:, 1]
            outside = np.any((P < lo) | (P > hi), axis=1)
            if np.any(outside):
                i = int(np.argmax(outside))
                raise ValueError(
                    f"{what} {P[i].tolist()} m (row {i}) is outside the domain "
                    f"{self._domain.tolist()} m the parameters were learned on; feedforward there would be "
                    "extrapolated: learn there, or keep the task inside the domain"
                )
        return P

    def sampled_reference(self, reference: Reference, *, ts: float | None = None) -> Array:
        """The reference sampled at the feedforward's sampling time, (N,) or (N, n_axes) in m (ts checked as in
        :meth:`signal`): what a loop model is driven with."""
        return sample_reference(reference, self._ts(reference, ts))

    def path(self, reference: Reference, position: ArrayLike, *, ts: float | None = None) -> Array:
        """The positions p(t) = position + M r(t) of a move, (N, d) in m (not checked against the domain)."""
        p0 = finite_array(position, "position", ndim=(0, 1)).reshape(-1)
        if p0.shape != (self.dim,):
            raise ValueError(f"position must have {self.dim} coordinate(s) (m), got {p0.size}")
        r = self.sampled_reference(reference, ts=ts)
        r = r.reshape(r.shape[0], -1)
        if r.shape[1] != self.n_axes:
            raise ValueError(
                f"the reference has {r.shape[1]} axis/axes but the basis {self.n_axes}; give one column per axis"
            )
        P = np.repeat(p0[None, :], r.shape[0], axis=0)
        for a, m in enumerate(self._map):
            if m is not None:
                P[:, m] += r[:, a]
        return P

    def frozen_position(self, reference: Reference, position: ArrayLike, at: At = "start", *, ts: float | None = None):
        """Where a frozen evaluation takes θ, (d,) m: the move's first sample, its last, the middle of the stroke
        (half way between the two), or ``at`` itself when it is a position."""
        if isinstance(at, str):
            if at == "along":
                raise ValueError(
                    "at = 'along' is no frozen position: θ is then evaluated at p(t), sample by sample "
                    "(along_trajectory); give 'start', 'middle', 'end' or a position (m)"
                )
            if at not in ("start", "middle", "end"):
                raise ValueError(f"at must be 'start', 'middle', 'end', 'along' or a position (m), got {at!r}")
            P = self.path(reference, position, ts=ts)
            p = {"start": P[0], "end": P[-1], "middle": 0.5 * (P[0] + P[-1])}[at]
        else:
            p = finite_array(at, "at", ndim=(0, 1)).reshape(-1)
        return self.check_positions(p, "the frozen position" if isinstance(at, str) else "at")[0]

    # ------------------------------------------------------------------ evaluation
    def _ts(self, reference: Reference, ts: float | None) -> float | None:
        if ts is None:
            return self.ts
        step = positive_scalar(ts, "ts")
        if self.ts is not None and not np.isclose(step, self.ts, rtol=1e-9, atol=0.0):
            raise ValueError(f"ts = {ts} s differs from the sampling time {self.ts} s the parameters were learned at")
        return step

    def _psi(self, reference: Reference, ts: float | None) -> Array:
        """Ψ(r) as (N, n_axes, nθ)."""
        psi = self.basis.matrix(reference, ts=self._ts(reference, ts))
        return psi[:, None, :] if psi.ndim == 2 else psi

    def _kmfc(self, positions: Array) -> Array:
        """K_mfc ratios (n, n_axes) at positions (n, d)."""
        if self.k_mfc is None:
            return _unit_kmfc(positions, self.n_axes)
        k = np.asarray(self.k_mfc(positions), dtype=float)
        if k.shape == positions.shape[:-1]:
            k = k[..., None] * np.ones(self.n_axes)
        if k.shape != positions.shape[:-1] + (self.n_axes,) or not np.all(np.isfinite(k)):
            raise ValueError(
                f"k_mfc returned shape {k.shape} (or non-finite values); it must map ({positions.shape[0]}, "
                f"{self.dim}) positions to ({positions.shape[0]}, {self.n_axes}) finite ratios"
            )
        return k

    def _shape(self, f: Array) -> Array:
        return f[:, 0] if self.n_axes == 1 else f

    def theta(self, positions: ArrayLike, return_std: bool = False):
        """θ̄(p) (n, nθ), and σ(p) (n, nθ) with ``return_std``, at positions inside the domain (n, d) m."""
        P = self.check_positions(positions, "positions")
        return self.model.predict(P, return_std=return_std)

    def signal(self, reference: Reference, position: ArrayLike, *, at: At = "start", ts: float | None = None) -> Array:
        """The feedforward of a task at a frozen position: f = K_mfc(p*) Ψ(r) θ̄(p*).

        Parameters
        ----------
        reference
            The motion relative to ``position``: a :class:`gpff.trajectory.Profile` (or one per axis)
            or a sampled reference (N,) or (N, n_axes) in m.
        position
            The operating position the reference is relative to, (d,) m (for a reference starting at
            r = 0, as a campaign's does, the move's start).
        at
            Where θ is evaluated (p*): ``"start"``, ``"middle"`` or ``"end"`` of the move (see
            :meth:`frozen_position`), or an explicit position (d,) m; ``"along"``: at p(t), sample by
            sample (:meth:`along_trajectory`).
        ts
            Sampling time of a sampled reference, s (default: the one given at construction).

        Returns
        -------
        ndarray, shape (N,) for one axis, (N, n_axes) otherwise
            f in N.
        """
        if _is_along(at):
            return self.along_trajectory(reference, position, ts=ts)
        p = self.frozen_position(reference, position, at, ts=ts)
        theta = np.asarray(self.model.predict(p[None, :]), dtype=float)[0]
        psi = self._psi(reference, ts)
        return self._shape(self._kmfc(p[None, :])[0] * (psi @ theta))

    def bounds(
        self, reference: Reference, position: ArrayLike, k: float = 2.0, *, at: At = "start", ts: float | None = None
    ) -> FeedforwardBand:
        """f at θ̄ and at θ̄ ± k·σ, and its pointwise std (arguments as :meth:`signal`).

        Frozen at p* (``at`` = ``"start"``, ``"middle"``, ``"end"`` or a position), or with ``at="along"``
        at p(t) sample by sample: θ̄(p(t)) ± k·σ(p(t)). With a loop model the band predicts the error
        envelope of a task (the article's Fig. 12): :func:`gpff.envelope.error_envelope`.
        """
        kk = positive_scalar(k, "k", allow_zero=True)
        if _is_along(at):
            P = self.check_positions(self.path(reference, position, ts=ts), "the position along the move")
            mean, std = self.model.predict(P, return_std=True)
            th, sd = np.asarray(mean, dtype=float), np.asarray(std, dtype=float)
            psi = self._kmfc(P)[:, :, None] * self._psi(reference, ts)  # (N, n_axes, nθ)
            return FeedforwardBand(
                mean=self._shape(np.einsum("nal,nl->na", psi, th)),
                lower=self._shape(np.einsum("nal,nl->na", psi, th - kk * sd)),
                upper=self._shape(np.einsum("nal,nl->na", psi, th + kk * sd)),
                std=self._shape(np.sqrt(np.einsum("nal,nl->na", psi**2, sd**2))),
                position=P,
                theta=th,
                theta_std=sd,
                k=kk,
            )
        p = self.frozen_position(reference, position, at, ts=ts)
        mean, std = self.model.predict(p[None, :], return_std=True)
        th, sd = np.asarray(mean, dtype=float)[0], np.asarray(std, dtype=float)[0]
        psi = self._kmfc(p[None, :])[0][None, :, None] * self._psi(reference, ts)  # (N, n_axes, nθ)
        return FeedforwardBand(
            mean=self._shape(psi @ th),
            lower=self._shape(psi @ (th - kk * sd)),
            upper=self._shape(psi @ (th + kk * sd)),
            std=self._shape(np.sqrt(np.einsum("nal,l->na", psi**2, sd**2))),
            position=p,
            theta=th,
            theta_std=sd,
            k=kk,
        )

    def samples(
        self,
        reference: Reference,
        position: ArrayLike,
        n: int,
        rng: np.random.Generator | int,
        *,
        at: At = "start",
        ts: float | None = None,
        max_positions: int | None = MAX_PATH_POSITIONS,
    ) -> Array:
        """Feedforward signals from ``n`` joint posterior samples of θ (arguments as :meth:`signal`).

        Frozen (``at`` = ``"start"``, ``"middle"``, ``"end"`` or a position): θ is drawn jointly over the
        parameters (the GPs are independent) from its posterior at p*. Along the trajectory
        (``at="along"``): each sample is one draw of θ(p(t)) jointly over the positions the move visits,
        f_s(t) = K_mfc(p(t)) Ψ(r)(t) θ_s(p(t)) -- exact over at most ``max_positions`` distinct positions,
        otherwise at ``max_positions`` knots along the path with linear interpolation in between (module
        docstring; None: always exact, an N × N eigendecomposition per parameter). ``rng`` is an explicit
        :class:`numpy.random.Generator` or seed.

        Returns
        -------
        ndarray, shape (n, N) for one axis, (n, N, n_axes) otherwise
            f in N, one signal per sample.

        Raises
        ------
        ValueError
            For bad arguments, and along the trajectory for a model without a joint posterior covariance
            (``predict(..., return_cov=True)``; :class:`gpff.gp.ParameterModel` and
            :class:`gpff.export.ExportedModel` have one).
        """
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
            raise ValueError(f"n must be a positive int, got {n!r}")
        if rng is None:
            raise ValueError("rng must be a numpy.random.Generator or an int seed (explicit randomness)")
        gen = np.random.default_rng(rng)
        if _is_along(at):
            mean = np.asarray(self.along_trajectory(reference, position, ts=ts), dtype=float)
            factor = self.covariance_factor(reference, position, at="along", ts=ts, max_positions=max_positions)
            z = gen.standard_normal((int(n), factor.shape[-1]))
            return mean[None, ...] + np.moveaxis(factor @ z.T, -1, 0)
        p = self.frozen_position(reference, position, at, ts=ts)
        mean, std = self.model.predict(p[None, :], return_std=True)
        thetas = np.asarray(mean)[0] + gen.standard_normal((int(n), self.n_parameters)) * np.asarray(std)[0]
        psi = self._kmfc(p[None, :])[0][None, :, None] * self._psi(reference, ts)
        f = np.einsum("nal,sl->sna", psi, thetas)
        return f[:, :, 0] if self.n_axes == 1 else f

    def covariance_factor(
        self,
        reference: Reference,
        position: ArrayLike,
        *,
        at: At = "start",
        ts: float | None = None,
        max_positions: int | None = MAX_PATH_POSITIONS,
    ) -> Array:
        """A square-root factor F of the posterior covariance of f: cov(f) = F Fᵀ (arguments as :meth:`samples`).

        The posterior draws of :meth:`samples` are f̄ + F z with z standard normal. Filtered through a loop
        model column by column (``loop.process_sensitivity(F)``) F gives the covariance of the servo error,
        hence its pointwise std (:func:`gpff.envelope.error_envelope`). Frozen at p*: one column per
        parameter, K_mfc(p*) Ψ_l σ_l(p*). Along the trajectory: for each parameter l the columns
        K_mfc(p(t)) Ψ_l(t) R_l(t, j) with R_l Rₗᵀ the joint posterior covariance of θ_l(p(t)) (exact over at
        most ``max_positions`` distinct positions, else from knots along the path, module docstring);
        directions of zero variance are left out.

        Returns
        -------
        ndarray, shape (N, m) for one axis, (N, n_axes, m) otherwise
            N per unit normal deviate; m columns: nθ frozen; along, at most nθ × the number of knots (the
            distinct positions, or ``max_positions`` -- more only for a path with more corners than that:
            then every corner and the two ends).
        """
        if not _is_along(at):
            p = self.frozen_position(reference, position, at, ts=ts)
            _, std = self.model.predict(p[None, :], return_std=True)
            psi = self._kmfc(p[None, :])[0][None, :, None] * self._psi(reference, ts)  # (N, n_axes, nθ)
            factor = psi * np.asarray(std, dtype=float)[0][None, None, :]
            return factor[:, 0, :] if self.n_axes == 1 else factor
        P = self.check_positions(self.path(reference, position, ts=ts), "the position along the move")
        psi = self._kmfc(P)[:, :, None] * self._psi(reference, ts)  # (N, n_axes, nθ)
        roots = _path_roots(self.model, P, _max_positions(max_positions))
        factor = np.concatenate([psi[:, :, l, None] * R[:, None, :] for l, R in enumerate(roots)], axis=2)
        return factor[:, 0, :] if self.n_axes == 1 else factor

    def along_trajectory(
        self,
        reference: Reference,
        start_position: ArrayLike,
        *,
        ts: float | None = None,
        return_std: bool = False,
    ):
        """The feedforward with θ evaluated sample by sample along the move: f(t) = K_mfc(p(t)) Ψ(r)(t) θ̄(p(t)).

        Parameters
        ----------
        reference
            As in :meth:`signal`.
        start_position
            The position the reference is relative to, (d,) m: p(t) = start_position + M r(t)
            (module docstring); every p(t) must lie inside the domain.
        ts
            As in :meth:`signal`.
        return_std
            Also return the pointwise std of f (independent GPs, each at its own p(t)), N.

        Returns
        -------
        f : ndarray, shape (N,) or (N, n_axes)
            N.
        std : ndarray, same shape, with ``return_std``
            N.
        """
        P = self.check_positions(self.path(reference, start_position, ts=ts), "the position along the move")
        psi = self._kmfc(P)[:, :, None] * self._psi(reference, ts)  # (N, n_axes, nθ)
        if not return_std:
            theta = np.asarray(self.model.predict(P), dtype=float)
            return self._shape(np.einsum("nal,nl->na", psi, theta))
        mean, std = self.model.predict(P, return_std=True)
        f = np.einsum("nal,nl->na", psi, np.asarray(mean, dtype=float))
        s = np.sqrt(np.einsum("nal,nl->na", psi**2, np.asarray(std, dtype=float) ** 2))
        return self._shape(f), self._shape(s)


# ---------------------------------------------------------------------- the joint posterior along a path
def _is_along(at: object) -> bool:
    return isinstance(at, str) and at == "along"


def _max_positions(value: int | None) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 2:
        raise ValueError(
            f"max_positions must be an int >= 2 (knots of the joint draw along the path) or None, got {value!r}"
        )
    return int(value)


def _path_roots(model: Any, P: Array, max_positions: int | None) -> list[Array]:
    """For each parameter l, R_l (N, m_l) with R_l R_lᵀ ≈ cov θ_l(P) (exact over at most ``max_positions`` knots).

    Knots: the distinct positions of P when there are at most ``max_positions`` (or ``max_positions`` is None).
    Otherwise the corners of the path -- samples where the direction of motion turns by more than 45° from
    one (non-zero) step to the next, as where a move reverses: θ(p(s)) has a kink there -- and, for the rest
    of ``max_positions``, points equally spaced in arc length s along the piecewise-linear path P; each
    sample's row is the linear interpolation, in s, of the rows of its two neighbouring knots, scaled to the
    exact posterior std at that sample (an interpolated row alone has a smaller norm): the pointwise std is then
    exact and only the correlations between samples are interpolated.
    """
    unique, inverse = np.unique(P, axis=0, return_inverse=True)
    inverse = np.asarray(inverse).reshape(-1)
    if max_positions is None or unique.shape[0] <= max_positions:
        knots, lo, hi, w = unique, inverse, inverse, np.zeros(P.shape[0])
    else:
        steps = np.diff(P, axis=0)
        length = np.linalg.norm(steps, axis=1)
        s = np.concatenate([[0.0], np.cumsum(length)])
        moving = np.flatnonzero(length > 0)
        a, b = steps[moving[:-1]], steps[moving[1:]]
        turn = np.einsum("ij,ij->i", a, b) < np.sqrt(0.5) * length[moving[:-1]] * length[moving[1:]]
        corners = s[moving[1:][turn]]  # arc length of the sample where the direction turns
        grid = np.unique(np.concatenate([corners, np.linspace(0.0, s[-1], max(2, max_positions - corners.size))]))
        knots = np.column_stack([np.interp(grid, s, P[:, i]) for i in range(P.shape[1])])
        hi = np.clip(np.searchsorted(grid, s, side="right"), 1, grid.size - 1)
        lo = hi - 1
        w = np.clip((s - grid[lo]) / (grid[hi] - grid[lo]), 0.0, 1.0)
    try:
        _, cov = model.predict(knots, return_cov=True)
    except TypeError:
        raise ValueError(
            f"samples along the trajectory need the joint posterior covariance (predict(..., return_cov=True)), "
            f"which {type(model).__name__} does not give; use the fitted gpff.gp.ParameterModel "
            "(Campaign.feedforward()), or frozen samples (at='start', 'middle', 'end' or a position)"
        ) from None
    roots = []
    for c in np.asarray(cov, dtype=float):
        # One BLAS thread, as gpff.loop does: on a shared machine a second thread costs far more than it gains
        # (measured: eigh of 256 x 256 in 0.06 s on one thread, 2.8 s on two busy ones).
        with threadpool_limits(limits=1, user_api="blas"):
            lam, vec = np.linalg.eigh(0.5 * (c + c.T))
        keep = lam > max(float(lam[-1]), 0.0) * c.shape[0] * np.finfo(float).eps
        root = vec[:, keep] * np.sqrt(lam[keep])  # (n_knots, m), root rootᵀ = cov without its null space
        roots.append((1.0 - w)[:, None] * root[lo] + w[:, None] * root[hi])
    if knots is not unique:  # interpolated rows shrink the variance: scale each to the exact marginal std
        _, exact = model.predict(P, return_std=True)
        exact = np.asarray(exact, dtype=float).reshape(P.shape[0], -1)
        for l, root in enumerate(roots):
            norm = np.linalg.norm(root, axis=1)
            scale = np.divide(exact[:, l], norm, out=np.ones_like(norm), where=norm > 0)
            roots[l] = root * scale[:, None]
    return roots
