"""A kernel's matrix and gradient on fixed positions, for the hyperparameter search: distances computed once.

The search evaluates k(X, X) and dk/dθ at the same positions X at every L-BFGS-B step (a hundred
times or more per fit). scikit-learn's kernels recompute the pairwise distances at every call, and
they differentiate only k(X, X), so :class:`gpff.kernels.ReflectiveSymmetric` (eq. 35) evaluates its
base on the stacked [X; RX]: four times the n × n blocks it needs for a stationary base. For a
campaign of 100 distinct positions that was 70 % of a fit. Here every block of positions a kernel
meets is known before the search, its coordinate differences are computed once, and each
evaluation is a few elementwise operations on them (the closed forms below are scikit-learn's,
and tests/gp/test_prepared.py checks every kernel type against its ``__call__(X,
eval_gradient=True)``). A kernel type not listed here is evaluated by its own ``__call__``
(exact, without the saving), so every kernel works.

An evaluator maps the kernel's ``theta`` (its free log-hyperparameters, scikit-learn's order) to
``(K, K_gradient)`` of shapes (n_A, n_B) and (n_A, n_B, n_dims), in the kernel's unit.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from sklearn.base import clone
from sklearn.gaussian_process import kernels as skk

from gpff.kernels import FoldedKernel, OnAxes, ReflectiveSymmetric

__all__ = ["Evaluator", "prepare"]

Matrices = tuple[NDArray[np.float64], NDArray[np.float64]]
Evaluator = Callable[[NDArray[np.float64]], Matrices]


def prepare(kernel: skk.Kernel, X: NDArray[np.float64]) -> Evaluator:
    """The evaluator of ``kernel(X, eval_gradient=True)`` as a function of ``theta``.

    Parameters
    ----------
    kernel : Kernel
        A kernel (its hyperparameter values other than ``theta`` are taken as they are now).
    X : ndarray, shape (n, d)
        Positions in m.

    Returns
    -------
    Evaluator
        ``theta`` (kernel.n_dims,) → K (n, n), K_gradient (n, n, n_dims); equal to scikit-learn's
        to rounding.
    """
    X = np.asarray(X, dtype=float)
    return _compile(kernel, X, X, True)


def _compile(kernel: skk.Kernel, A: NDArray, B: NDArray, same: bool) -> Evaluator:
    """Evaluator of the block k(A, B); ``same``: A is the X of a k(X, X) (white noise on its diagonal)."""
    if isinstance(kernel, (skk.Sum, skk.Product)):
        return _combined(kernel, A, B, same)
    if isinstance(kernel, skk.Exponentiation):
        return _power(kernel, A, B, same)
    if isinstance(kernel, OnAxes):
        cols = list(kernel.columns(A.shape[1]))
        return _compile(kernel.kernel, A[:, cols], B[:, cols], same)
    if isinstance(kernel, FoldedKernel):
        return _compile(kernel.kernel, kernel.fold(A), kernel.fold(B), same)
    if isinstance(kernel, ReflectiveSymmetric) and same:
        return _reflective(kernel, A)
    leaf = _LEAVES.get(type(kernel))
    if leaf is not None and _closed_form(kernel, A.shape[1]):
        return leaf(kernel, A, B, same)
    return _by_call(kernel, A, B, same)


def _closed_form(kernel: skk.Kernel, d: int) -> bool:
    """Whether the closed form below applies: a Matern of ν ∈ {½, 3/2, 5/2, ∞}, one length scale or one per
    input column (anything else is the kernel's own ``__call__``, which raises scikit-learn's error)."""
    if isinstance(kernel, skk.Matern) and float(kernel.nu) not in _MATERN:
        return False
    return not isinstance(kernel, skk.RBF) or np.size(kernel.length_scale) in (1, d)


def _by_call(kernel: skk.Kernel, A: NDArray, B: NDArray, same: bool) -> Evaluator:
    """The kernel's own ``__call__`` (k(X, X) only is differentiated: a cross block is cut from the stacked one)."""
    work = clone(kernel)
    n = A.shape[0]

    def evaluate(theta: NDArray) -> Matrices:
        work.theta = theta
        if same:
            return work(A, eval_gradient=True)
        K, G = work(np.vstack([A, B]), eval_gradient=True)
        return K[:n, n:], G[:n, n:]

    return evaluate


def _combined(kernel: skk.Kernel, A: NDArray, B: NDArray, same: bool) -> Evaluator:
    """Sum and Product: θ is the first kernel's followed by the second's."""
    f1, f2 = _compile(kernel.k1, A, B, same), _compile(kernel.k2, A, B, same)
    p = kernel.k1.n_dims
    product = isinstance(kernel, skk.Product)

    def evaluate(theta: NDArray) -> Matrices:
        (K1, G1), (K2, G2) = f1(theta[:p]), f2(theta[p:])
        if product:
            return K1 * K2, np.concatenate([G1 * K2[:, :, None], K1[:, :, None] * G2], axis=2)
        return K1 + K2, np.concatenate([G1, G2], axis=2)

    return evaluate


def _power(kernel: skk.Exponentiation, A: NDArray, B: NDArray, same: bool) -> Evaluator:
    base, e = _compile(kernel.kernel, A, B, same), float(kernel.exponent)

    def evaluate(theta: NDArray) -> Matrices:
        K, G = base(theta)
        return K**e, G * (e * K[:, :, None] ** (e - 1))

    return evaluate


def _reflective(kernel: ReflectiveSymmetric, X: NDArray) -> Evaluator:
    """Eq. (35) on X from the base's blocks on (X, X) and (X, RX) (and (RX, X), (RX, RX) for a non-invariant base)."""
    RX = kernel.reflect(X)
    pairs = [(X, X, True), (X, RX, False)]
    if not kernel.kernel.is_stationary():
        pairs += [(RX, X, False), (RX, RX, True)]
    parts = [_compile(kernel.kernel, a, b, s) for a, b, s in pairs]
    return lambda theta: kernel.combine_blocks([f(theta) for f in parts])


# --------------------------------------------------------------------------- leaves
def _values(kernel: skk.Kernel, theta: NDArray) -> tuple[dict[str, NDArray], list[str]]:
    """Hyperparameter values (free ones from ``theta``) and the names of the free ones, in theta's order."""
    values, free, i = {}, [], 0
    for h in kernel.hyperparameters:
        if h.fixed:
            values[h.name] = np.asarray(getattr(kernel, h.name), dtype=float)
        else:
            values[h.name] = np.exp(theta[i : i + h.n_elements]).reshape(np.shape(getattr(kernel, h.name)))
            free.append(h.name)
            i += h.n_elements
    return values, free


def _squared_differences(A: NDArray, B: NDArray) -> NDArray:
    """(a_i − b_j)² per coordinate, shape (n_A, n_B, d), m²."""
    return (A[:, None, :] - B[None, :, :]) ** 2


def _scaled(D2: NDArray, length_scale: NDArray) -> tuple[NDArray, NDArray, bool]:
    """r² = Σ_a D2_a / l_a², the per-axis terms (n_A, n_B, d or 1) and whether l is one per axis."""
    anisotropic = length_scale.size > 1
    if anisotropic:
        D = D2 / length_scale.ravel() ** 2
        return D.sum(axis=2), D, True
    r2 = D2.sum(axis=2) / float(length_scale.ravel()[0]) ** 2
    return r2, r2[:, :, None], False


def _gradient(columns: list[NDArray], n_a: int, n_b: int) -> NDArray:
    return np.concatenate(columns, axis=2) if columns else np.zeros((n_a, n_b, 0))


def _stationary(shape: Callable[[NDArray, NDArray], Matrices]) -> Callable[..., Evaluator]:
    """A leaf K = f(r) of the scaled distance r: ``shape(r², D)`` → (K, dK/dlog l) with D the per-axis terms."""

    def build(kernel: skk.Kernel, A: NDArray, B: NDArray, same: bool) -> Evaluator:
        D2 = _squared_differences(A, B)

        def evaluate(theta: NDArray) -> Matrices:
            values, free = _values(kernel, theta)
            r2, D, _ = _scaled(D2, values["length_scale"])
            K, dK = shape(r2, D)
            return K, _gradient([dK] if "length_scale" in free else [], *K.shape)

        return evaluate

    return build


def _rbf(r2: NDArray, D: NDArray) -> Matrices:
    K = np.exp(-0.5 * r2)
    return K, K[:, :, None] * D


def _matern_half(r2: NDArray, D: NDArray) -> Matrices:
    r = np.sqrt(r2)
    K = np.exp(-r)
    with np.errstate(divide="ignore", invalid="ignore"):
        G = K[:, :, None] * D / r[:, :, None]
    G[~np.isfinite(G)] = 0.0  # r = 0: the gradient's limit
    return K, G


def _matern_three_halves(r2: NDArray, D: NDArray) -> Matrices:
    r = math.sqrt(3.0) * np.sqrt(r2)
    e = np.exp(-r)
    return (1.0 + r) * e, 3.0 * D * e[:, :, None]


def _matern_five_halves(r2: NDArray, D: NDArray) -> Matrices:
    r = math.sqrt(5.0) * np.sqrt(r2)
    e = np.exp(-r)
    return (1.0 + r + r**2 / 3.0) * e, (5.0 / 3.0) * D * ((1.0 + r) * e)[:, :, None]


_MATERN: dict[float, Callable[[NDArray, NDArray], Matrices]] = {
    0.5: _matern_half,
    1.5: _matern_three_halves,
    2.5: _matern_five_halves,
    math.inf: _rbf,
}


def _matern(kernel: skk.Kernel, A: NDArray, B: NDArray, same: bool) -> Evaluator:
    return _stationary(_MATERN[float(kernel.nu)])(kernel, A, B, same)


def _periodic(kernel: skk.Kernel, A: NDArray, B: NDArray, same: bool) -> Evaluator:
    d = np.sqrt(_squared_differences(A, B).sum(axis=2))

    def evaluate(theta: NDArray) -> Matrices:
        values, free = _values(kernel, theta)
        ell, period = float(values["length_scale"]), float(values["periodicity"])
        arg = np.pi * d / period
        s = np.sin(arg)
        K = np.exp(-2.0 * (s / ell) ** 2)
        columns = []
        if "length_scale" in free:
            columns.append((4.0 / ell**2 * s**2 * K)[:, :, None])
        if "periodicity" in free:
            columns.append((4.0 * arg / ell**2 * np.cos(arg) * s * K)[:, :, None])
        return K, _gradient(columns, *K.shape)

    return evaluate


def _rational_quadratic(kernel: skk.Kernel, A: NDArray, B: NDArray, same: bool) -> Evaluator:
    d2 = _squared_differences(A, B).sum(axis=2)

    def evaluate(theta: NDArray) -> Matrices:
        values, free = _values(kernel, theta)
        alpha, ell = float(values["alpha"]), float(values["length_scale"])
        base = 1.0 + d2 / (2.0 * alpha * ell**2)
        K = base**-alpha
        columns = []
        if "alpha" in free:
            columns.append((K * (-alpha * np.log(base) + d2 / (2.0 * ell**2 * base)))[:, :, None])
        if "length_scale" in free:
            columns.append((d2 * K / (ell**2 * base))[:, :, None])
        return K, _gradient(columns, *K.shape)

    return evaluate


def _dot_product(kernel: skk.Kernel, A: NDArray, B: NDArray, same: bool) -> Evaluator:
    inner = A @ B.T

    def evaluate(theta: NDArray) -> Matrices:
        values, free = _values(kernel, theta)
        s2 = float(values["sigma_0"]) ** 2
        K = inner + s2
        return K, _gradient([np.full((*K.shape, 1), 2.0 * s2)] if free else [], *K.shape)

    return evaluate


def _constant(kernel: skk.Kernel, A: NDArray, B: NDArray, same: bool) -> Evaluator:
    shape = (A.shape[0], B.shape[0])

    def evaluate(theta: NDArray) -> Matrices:
        values, free = _values(kernel, theta)
        K = np.full(shape, float(values["constant_value"]))
        return K, _gradient([K[:, :, None]] if free else [], *shape)

    return evaluate


def _white(kernel: skk.Kernel, A: NDArray, B: NDArray, same: bool) -> Evaluator:
    unit = np.eye(A.shape[0]) if same else np.zeros((A.shape[0], B.shape[0]))

    def evaluate(theta: NDArray) -> Matrices:
        values, free = _values(kernel, theta)
        K = float(values["noise_level"]) * unit
        return K, _gradient([K[:, :, None]] if free else [], *K.shape)

    return evaluate


_LEAVES: dict[type, Callable[[skk.Kernel, NDArray, NDArray, bool], Evaluator]] = {
    skk.RBF: _stationary(_rbf),
    skk.Matern: _matern,
    skk.ExpSineSquared: _periodic,
    skk.RationalQuadratic: _rational_quadratic,
    skk.DotProduct: _dot_product,
    skk.ConstantKernel: _constant,
    skk.WhiteKernel: _white,
}
