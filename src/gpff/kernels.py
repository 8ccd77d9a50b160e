"""Kernels carrying physical prior knowledge, composable with scikit-learn kernels.

Three wrappers around any :class:`sklearn.gaussian_process.kernels.Kernel`:

* :class:`ReflectiveSymmetric` -- eq. (35) of Poot et al. (2024): functions that
  are mirror symmetric about a plane ``p_a = c`` (the CS1 beam is symmetric about
  its centre).  Optionally normalised so that the prior variance is uniform.
* :class:`FoldedKernel` -- the other symmetric prior: the base kernel applied to
  the folded coordinate ``c + |p - c|``.  Uniform prior variance.
* :class:`OnAxes` -- the base kernel applied to a subset of the input columns,
  e.g. a periodic kernel along x only (motor force ripple with the magnet pitch)
  multiplied by a squared exponential on (x, y).

All three derive from :class:`WrapperKernel` (the base for your own wrappers) and
behave like scikit-learn's ``Exponentiation`` kernel: the wrapped
kernel's hyperparameters appear prefixed with ``kernel__``; ``theta`` and
``bounds`` delegate to it; ``get_params``/``set_params``/``clone`` work; they can
be used inside ``Sum``/``Product`` kernels and in ``GaussianProcessRegressor``;
``eval_gradient=True`` returns the exact gradient with respect to the wrapped
kernel's log-hyperparameters.

Inputs ``X``, ``Y`` are positions of shape (n, d) in m; kernel values are in the
unit of the wrapped kernel (the parameter's unit squared).
"""

from __future__ import annotations

import operator
from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.gaussian_process.kernels import Hyperparameter, Kernel

__all__ = ["FoldedKernel", "OnAxes", "ReflectiveSymmetric", "WrapperKernel"]

_DIAG_CHUNK = 256  # rows per block when a cross-diagonal k(x_i, R x_i) is needed


# --------------------------------------------------------------------------- helpers
def _check_axes(axes: object, n_features: int | None = None) -> tuple[int, ...]:
    """Return ``axes`` as a tuple of distinct non-negative ints (checked against ``n_features``)."""
    if isinstance(axes, (int, np.integer)):
        axes = (axes,)
    if not isinstance(axes, Iterable):
        raise ValueError(f"axes must be an int or a sequence of ints, got {axes!r}")
    try:
        out = tuple(operator.index(a) for a in axes)
    except TypeError:
        raise ValueError(f"axes must be an int or a sequence of ints, got {axes!r}") from None
    if not out:
        raise ValueError("axes must name at least one input column, got an empty sequence")
    if len(set(out)) != len(out) or min(out) < 0:
        raise ValueError(f"axes must be distinct non-negative column indices, got {out}")
    if n_features is not None and max(out) >= n_features:
        raise ValueError(
            f"axes {out} refer to column {max(out)} but the input has only {n_features} column(s); "
            "pass positions of shape (n, d) with d > max(axes)"
        )
    return out


def _check_center(center: object, n_axes: int) -> NDArray[np.float64]:
    """Return the mirror centre as an array of shape (n_axes,) in m."""
    try:
        c = np.asarray(center, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"center must be a real scalar or a sequence of reals, got {center!r}") from None
    if c.ndim == 0:
        c = np.full(n_axes, float(c))
    if c.shape != (n_axes,):
        raise ValueError(f"center must be a scalar or have one entry per axis ({n_axes}), got shape {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ValueError(f"center must be finite, got {c}")
    return c


def _as_2d(X: ArrayLike, name: str = "X") -> NDArray[np.float64]:
    arr = np.asarray(X, dtype=float)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array of positions (n, d), got shape {arr.shape}")
    return arr


def _cross_diag(kernel: Kernel, A: NDArray[np.float64], B: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return ``[k(a_i, b_i)]_i`` (shape (n,)) in blocks, without forming the full n x n matrix.

    scikit-learn kernels have no "paired" evaluation, so small diagonal blocks are used.
    """
    out = np.empty(A.shape[0])
    for start in range(0, A.shape[0], _DIAG_CHUNK):
        stop = min(start + _DIAG_CHUNK, A.shape[0])
        out[start:stop] = np.diag(kernel(A[start:stop], B[start:stop]))
    return out


class WrapperKernel(Kernel):
    """Base of kernels wrapping one kernel ``self.kernel``: hyperparameters delegate to it (as sklearn's
    ``Exponentiation``), prefixed ``kernel__``.

    A subclass sets ``self.kernel`` (and its own constructor parameters) in
    ``__init__`` and defines ``__call__``, ``diag`` and ``is_stationary``; ``theta``,
    ``bounds``, ``hyperparameters``, ``get_params`` (deep), ``clone`` and ``==``
    work.  Register it in a :class:`gpff.kernel_registry.KernelRegistry` to use it
    in spec tables and JSON documents.
    """

    kernel: Kernel

    def get_params(self, deep: bool = True) -> dict[str, object]:
        """Constructor parameters; with ``deep`` also the wrapped kernel's, prefixed ``kernel__``."""
        params = super().get_params(deep=False)
        if deep:
            params.update(("kernel__" + k, v) for k, v in self.kernel.get_params(deep=True).items())
        return params

    @property
    def hyperparameters(self) -> list[Hyperparameter]:
        """The wrapped kernel's hyperparameters, names prefixed ``kernel__``."""
        return [
            Hyperparameter("kernel__" + h.name, h.value_type, h.bounds, h.n_elements, h.fixed)
            for h in self.kernel.hyperparameters
        ]

    @property
    def theta(self) -> NDArray[np.float64]:
        """Log of the wrapped kernel's free hyperparameters, shape (n_dims,)."""
        return self.kernel.theta

    @theta.setter
    def theta(self, theta: NDArray[np.float64]) -> None:
        self.kernel.theta = theta

    @property
    def bounds(self) -> NDArray[np.float64]:
        """Log-bounds of the wrapped kernel's free hyperparameters, shape (n_dims, 2)."""
        return self.kernel.bounds

    @property
    def requires_vector_input(self) -> bool:
        return True

    def __eq__(self, other: object) -> bool:
        if type(self) is not type(other):
            return False
        mine, theirs = self.get_params(deep=False), other.get_params(deep=False)
        if mine.keys() != theirs.keys():
            return False
        for key, value in mine.items():
            if isinstance(value, Kernel):
                if not value == theirs[key]:
                    return False
            elif not np.array_equal(np.asarray(value), np.asarray(theirs[key])):
                return False
        return True

    __hash__ = None  # type: ignore[assignment]  # mutable, like every sklearn kernel


# --------------------------------------------------------------------------- kernels
class ReflectiveSymmetric(WrapperKernel):
    r"""Axis-aligned reflective symmetric kernel, eq. (35).

    .. math::
        k_s(p, p') = k(p, p') + k(p, R p'),

    with ``R`` mirroring the coordinates ``axes`` about ``center``:
    ``(R p)_a = 2 c_a - p_a``.  Samples satisfy ``g(R p) = g(p)`` and, for a smooth
    base kernel, have zero slope across the mirror plane.

    **Prior variance (choose explicitly).**  With ``normalized=False`` (the
    article's eq. 35) the prior variance is ``k(p, p) + k(p, R p)``: for a
    stationary base of variance σ_f it is 2σ_f on the mirror plane and → σ_f far
    from it, so variance-driven experiment design (MI, entropy) is drawn to the
    symmetry point.  With ``normalized=True`` the kernel is rescaled to the base
    kernel's variance,

    .. math::
        k_n(p, p') = k_s(p, p') \sqrt{\frac{k(p,p)\,k(p',p')}{k_s(p,p)\,k_s(p',p')}},

    a uniform-variance symmetric prior (σ_f everywhere for a stationary base),
    smooth across the mirror (for a base that is not R-invariant, the target
    variance is the mirror average ½[k(p,p) + k(Rp,Rp)]).  :class:`FoldedKernel` is
    another uniform-variance symmetric prior (with a kink at the mirror).  All are
    valid priors; which one is used must be a deliberate modelling choice.

    **Base kernels.**  For a stationary base (``kernel.is_stationary()``; every
    scikit-learn stationary kernel is even in each coordinate difference, hence
    invariant under ``R``) eq. (35) is evaluated as written.  For a non-stationary
    base (e.g. ``DotProduct``) eq. (35) would not be symmetric; then the
    symmetrised form ``½[k(p,p') + k(p,Rp') + k(Rp,p') + k(Rp,Rp')]`` is used,
    which is symmetric, positive semi-definite, ``R``-invariant, and equal to
    eq. (35) for an ``R``-invariant base.

    Parameters
    ----------
    kernel : Kernel
        Base kernel on positions of shape (n, d) in m (e.g. ``ConstantKernel * RBF``).
    axes : int or sequence of int, default (0,)
        Input columns that are mirrored.
    center : float or sequence of float, default 0.0
        Mirror position per axis in m (scalar: same for every axis).
    normalized : bool, default False
        Rescale to the base kernel's prior variance (see above).

    Notes
    -----
    Gradients with respect to the base hyperparameters are exact: the base kernel
    is evaluated with ``eval_gradient=True`` on the stacked positions ``[X; RX]``
    (scikit-learn only differentiates k(X, X)) and the blocks are combined.  This
    costs four base evaluations of size n.
    """

    def __init__(
        self,
        kernel: Kernel,
        axes: int | Sequence[int] = (0,),
        center: float | Sequence[float] = 0.0,
        normalized: bool = False,
    ) -> None:
        _check_center(center, len(_check_axes(axes)))  # fail early; stored unchanged (sklearn clone)
        self.kernel = kernel
        self.axes = axes
        self.center = center
        self.normalized = normalized

    # -- geometry
    def _reflect(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        axes = list(_check_axes(self.axes, X.shape[1]))
        c = _check_center(self.center, len(axes))
        RX = X.copy()
        RX[:, axes] = 2.0 * c - X[:, axes]
        return RX

    def reflect(self, X: ArrayLike) -> NDArray[np.float64]:
        """Mirror positions: ``R X``.

        Parameters
        ----------
        X : array_like, shape (n, d)
            Positions in m.

        Returns
        -------
        ndarray, shape (n, d)
            Mirrored positions in m.
        """
        return self._reflect(_as_2d(X))

    @property
    def _invariant(self) -> bool:
        return bool(self.kernel.is_stationary())

    # -- evaluation
    def _sym_diag(self, X: NDArray[np.float64], RX: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        """Target variance ``a`` and symmetric diagonal ``s`` (both shape (n,)).

        ``a`` is the base variance k(p, p), mirror-averaged ½[k(p,p) + k(Rp,Rp)] for a
        base that is not R-invariant (so that the normalised kernel stays invariant).
        """
        a = self.kernel.diag(X)
        cross = _cross_diag(self.kernel, X, RX)
        if self._invariant:
            return a, a + cross
        a = 0.5 * (a + self.kernel.diag(RX))
        return a, a + cross

    @staticmethod
    def _weights(a: NDArray, s: NDArray) -> NDArray:
        """``sqrt(a / s)`` with 0 where the symmetric variance vanishes."""
        w = np.zeros_like(s)
        ok = (s > 0.0) & (a > 0.0)
        w[ok] = np.sqrt(a[ok] / s[ok])
        return w

    def __call__(self, X: ArrayLike, Y: ArrayLike | None = None, eval_gradient: bool = False):
        """Kernel matrix, and optionally its gradient.

        Parameters
        ----------
        X : array_like, shape (n, d)
            Positions in m.
        Y : array_like, shape (m, d), optional
            Second positions in m; ``None`` means ``X`` (then white-noise terms of
            the base kernel appear on the diagonal, as in scikit-learn).
        eval_gradient : bool
            Also return the gradient with respect to ``theta`` (only with ``Y=None``).

        Returns
        -------
        K : ndarray, shape (n, m)
        K_gradient : ndarray, shape (n, n, n_dims), only with ``eval_gradient``
        """
        X = _as_2d(X)
        RX = self._reflect(X)
        if eval_gradient:
            if Y is not None:
                raise ValueError("Gradient can only be evaluated when Y is None.")
            return self._call_gradient(X, RX)
        base = self.kernel
        if Y is None:
            KX = base(X)
            if self._invariant:
                K = KX + base(X, RX)
                a = np.diag(KX).copy()
            else:
                KR = base(RX)
                K = 0.5 * (KX + base(X, RX) + base(RX, X) + KR)
                a = 0.5 * (np.diag(KX) + np.diag(KR))
            K = 0.5 * (K + K.T)  # exact symmetry (rounding of 2c - x differs per side)
            if self.normalized:
                w = self._weights(a, np.diag(K).copy())
                K = K * np.outer(w, w)  # outer: w_i w_j == w_j w_i exactly, K stays symmetric
            return K
        Y = _as_2d(Y, "Y")
        RY = self._reflect(Y)
        if self._invariant:
            K = base(X, Y) + base(X, RY)
        else:
            K = 0.5 * (base(X, Y) + base(X, RY) + base(RX, Y) + base(RX, RY))
        if self.normalized:
            wx = self._weights(*self._sym_diag(X, RX))
            wy = self._weights(*self._sym_diag(Y, RY))
            K = K * np.outer(wx, wy)
        return K

    def _call_gradient(self, X: NDArray, RX: NDArray) -> tuple[NDArray, NDArray]:
        n = X.shape[0]
        Kz, Gz = self.kernel(np.vstack([X, RX]), eval_gradient=True)
        blocks = [(Kz[:n, :n], Gz[:n, :n]), (Kz[:n, n:], Gz[:n, n:])]
        if not self._invariant:
            blocks += [(Kz[n:, :n], Gz[n:, :n]), (Kz[n:, n:], Gz[n:, n:])]
        return self.combine_blocks(blocks)

    def combine_blocks(self, blocks: Sequence[tuple[NDArray, NDArray]]) -> tuple[NDArray, NDArray]:
        """The kernel matrix on X and its gradient from the base kernel's blocks.

        Parameters
        ----------
        blocks : sequence of (K, G)
            The base kernel and its gradient (n, n) and (n, n, n_dims) on (X, X) and (X, RX), and,
            for a base that is not R-invariant (``kernel.is_stationary()`` false), also on (RX, X)
            and (RX, RX); X in m.

        Returns
        -------
        K : ndarray, shape (n, n)
        K_gradient : ndarray, shape (n, n, n_dims)
        """
        (Kxx, Gxx), (Kxr, Gxr) = blocks[0], blocks[1]
        if self._invariant:
            K, G = Kxx + Kxr, Gxx + Gxr
        else:
            (Krx, Grx), (Krr, Grr) = blocks[2], blocks[3]
            K = 0.5 * (Kxx + Kxr + Krx + Krr)
            G = 0.5 * (Gxx + Gxr + Grx + Grr)
        K = 0.5 * (K + K.T)
        G = 0.5 * (G + G.transpose(1, 0, 2))
        if not self.normalized:
            return K, G
        a, da = np.diag(Kxx).copy(), np.einsum("iip->ip", Gxx)
        if not self._invariant:
            a = 0.5 * (a + np.diag(Krr))
            da = 0.5 * (da + np.einsum("iip->ip", Grr))
        s, ds = np.diag(K).copy(), np.einsum("iip->ip", G)
        w = self._weights(a, s)
        ok = w > 0.0
        u = np.zeros_like(da)  # d log w / d theta, shape (n, n_dims)
        u[ok] = 0.5 * (da[ok] / a[ok, None] - ds[ok] / s[ok, None])
        ww = np.outer(w, w)
        Kn = K * ww
        Gn = G * ww[:, :, None] + Kn[:, :, None] * (u[:, None, :] + u[None, :, :])
        return Kn, Gn

    def diag(self, X: ArrayLike) -> NDArray[np.float64]:
        """Prior variance ``k_s(x_i, x_i)``, shape (n,), without forming the n x n matrix."""
        X = _as_2d(X)
        a, s = self._sym_diag(X, self._reflect(X))
        if self.normalized:
            return s * self._weights(a, s) ** 2
        return s

    def is_stationary(self) -> bool:
        """Not stationary: ``k(p, R p')`` depends on the distance to the mirror plane."""
        return False

    def __repr__(self) -> str:
        return (
            f"ReflectiveSymmetric({self.kernel!r}, axes={self.axes!r}, center={self.center!r}"
            f"{', normalized=True' if self.normalized else ''})"
        )


class FoldedKernel(WrapperKernel):
    r"""Symmetric kernel by folding: the base kernel on ``c + |p - c|`` along ``axes``.

    .. math::
        k_f(p, p') = k(F p, F p'),\quad (F p)_a = c_a + |p_a - c_a| \text{ on the given axes}.

    On the half space ``p_a ≥ c_a`` it *is* the base kernel; the other half is its
    mirror image.  For a stationary base the prior variance is uniform (σ_f
    everywhere), unlike eq. (35) (see :class:`ReflectiveSymmetric`).  Samples are
    symmetric but generally have a kink (non-zero one-sided slopes) at the mirror
    plane; use ``ReflectiveSymmetric(normalized=True)`` for a smooth uniform-variance
    symmetric prior.

    Parameters
    ----------
    kernel : Kernel
        Base kernel on positions (n, d) in m.
    axes : int or sequence of int, default (0,)
        Input columns that are folded.
    center : float or sequence of float, default 0.0
        Fold position per axis in m.
    """

    def __init__(
        self,
        kernel: Kernel,
        axes: int | Sequence[int] = (0,),
        center: float | Sequence[float] = 0.0,
    ) -> None:
        _check_center(center, len(_check_axes(axes)))
        self.kernel = kernel
        self.axes = axes
        self.center = center

    def fold(self, X: ArrayLike) -> NDArray[np.float64]:
        """Folded positions ``F X``, shape (n, d) in m."""
        X = _as_2d(X)
        axes = list(_check_axes(self.axes, X.shape[1]))
        c = _check_center(self.center, len(axes))
        FX = X.copy()
        FX[:, axes] = c + np.abs(X[:, axes] - c)
        return FX

    def __call__(self, X: ArrayLike, Y: ArrayLike | None = None, eval_gradient: bool = False):
        """Kernel matrix (n, m) and, with ``eval_gradient``, its gradient (n, n, n_dims)."""
        FY = None if Y is None else self.fold(Y)
        return self.kernel(self.fold(X), FY, eval_gradient=eval_gradient)

    def diag(self, X: ArrayLike) -> NDArray[np.float64]:
        """Prior variance, shape (n,)."""
        return self.kernel.diag(self.fold(X))

    def is_stationary(self) -> bool:
        """Not stationary (depends on the distance to the fold)."""
        return False

    def __repr__(self) -> str:
        return f"FoldedKernel({self.kernel!r}, axes={self.axes!r}, center={self.center!r})"


class OnAxes(WrapperKernel):
    """The base kernel applied to a subset of the input columns.

    ``OnAxes(ExpSineSquared(periodicity=pitch), axes=(0,)) * RBF([lx, ly])`` is a
    ripple periodic in x (magnet pitch) whose amplitude varies smoothly over (x, y).

    Parameters
    ----------
    kernel : Kernel
        Kernel on positions of shape (n, len(axes)).
    axes : int or sequence of int, default (0,)
        Input columns handed to ``kernel``, in this order.
    """

    def __init__(self, kernel: Kernel, axes: int | Sequence[int] = (0,)) -> None:
        _check_axes(axes)
        self.kernel = kernel
        self.axes = axes

    def columns(self, n_features: int) -> tuple[int, ...]:
        """The input columns handed to the wrapped kernel (checked against ``n_features``)."""
        return _check_axes(self.axes, n_features)

    def select(self, X: ArrayLike) -> NDArray[np.float64]:
        """Selected columns, shape (n, len(axes)) in m."""
        X = _as_2d(X)
        return X[:, list(_check_axes(self.axes, X.shape[1]))]

    def __call__(self, X: ArrayLike, Y: ArrayLike | None = None, eval_gradient: bool = False):
        """Kernel matrix (n, m) and, with ``eval_gradient``, its gradient (n, n, n_dims)."""
        SY = None if Y is None else self.select(Y)
        return self.kernel(self.select(X), SY, eval_gradient=eval_gradient)

    def diag(self, X: ArrayLike) -> NDArray[np.float64]:
        """Prior variance, shape (n,)."""
        return self.kernel.diag(self.select(X))

    def is_stationary(self) -> bool:
        """Stationary exactly when the base kernel is."""
        return bool(self.kernel.is_stationary())

    def __repr__(self) -> str:
        return f"OnAxes({self.kernel!r}, axes={self.axes!r})"
