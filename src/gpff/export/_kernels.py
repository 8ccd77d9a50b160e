"""Kernels as plain JSON nodes (docs/deployment.md, 'Kernel nodes'): conversion from scikit-learn/gpff kernels,
validation of a read node, and a NumPy evaluation that needs neither.

A node is ``{"type": ..., fields..., children...}``; its input is a position vector of the node's
dimension (the root: d; below an ``on_axes`` node: the number of its axes), in m. Two functions define
each node: the cross-covariance ``k(x, y)`` of a query x with a training input y, and the prior
variance ``k(x, x)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sklearn.gaussian_process import kernels as skk

from gpff.kernels import FoldedKernel, OnAxes, ReflectiveSymmetric, _check_axes, _check_center

Array = NDArray[np.float64]


class ExportError(ValueError):
    """A model cannot be exported, or an export file cannot be read; the message says what and how to fix it."""


#: Node type → (required scalar/list fields, child key or None). The schema of a kernel node.
NODE_FIELDS: dict[str, tuple[tuple[str, ...], str | None]] = {
    "constant": (("value",), None),
    "rbf": (("length_scale",), None),
    "matern": (("length_scale", "nu"), None),
    "periodic": (("length_scale", "periodicity"), None),
    "rational_quadratic": (("length_scale", "alpha"), None),
    "dot_product": (("sigma_0",), None),
    "exponentiation": (("exponent",), "kernel"),
    "sum": ((), "terms"),
    "product": ((), "factors"),
    "reflective": (("axes", "center", "normalized", "base_invariant"), "kernel"),
    "folded": (("axes", "center"), "kernel"),
    "on_axes": (("axes",), "kernel"),
}

_MATERN_NU = (0.5, 1.5, 2.5)


def _length(value: Any, name: str) -> float | list[float]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return float(arr)
    return [float(v) for v in arr.reshape(-1)]


def kernel_node(kernel: skk.Kernel, where: str = "kernel") -> dict[str, Any]:
    """The JSON node of a fitted kernel tree; ExportError naming a kernel that has no exported form."""
    t = type(kernel)
    if t is skk.ConstantKernel:
        return {"type": "constant", "value": float(kernel.constant_value)}
    if t is skk.RBF:
        return {"type": "rbf", "length_scale": _length(kernel.length_scale, where)}
    if t is skk.Matern:
        nu = float(kernel.nu)
        if math.isinf(nu):
            return {"type": "rbf", "length_scale": _length(kernel.length_scale, where)}
        if nu not in _MATERN_NU:
            raise ExportError(
                f"{where}: kernel Matern with nu = {nu:g} cannot be exported (only nu = 0.5, 1.5, 2.5 or inf have a "
                "closed form without Bessel functions); configure nu = 0.5, 1.5 or 2.5"
            )
        return {"type": "matern", "nu": nu, "length_scale": _length(kernel.length_scale, where)}
    if t is skk.ExpSineSquared:
        return {
            "type": "periodic",
            "length_scale": _scalar(kernel.length_scale, where, "ExpSineSquared length_scale"),
            "periodicity": _scalar(kernel.periodicity, where, "ExpSineSquared periodicity"),
        }
    if t is skk.RationalQuadratic:
        return {
            "type": "rational_quadratic",
            "length_scale": _scalar(kernel.length_scale, where, "RationalQuadratic length_scale"),
            "alpha": float(kernel.alpha),
        }
    if t is skk.DotProduct:
        return {"type": "dot_product", "sigma_0": float(kernel.sigma_0)}
    if t is skk.Exponentiation:
        return {
            "type": "exponentiation",
            "exponent": float(kernel.exponent),
            "kernel": kernel_node(kernel.kernel, f"{where}.kernel"),
        }
    if t is skk.Sum:
        return {"type": "sum", "terms": [kernel_node(kernel.k1, f"{where}.k1"), kernel_node(kernel.k2, f"{where}.k2")]}
    if t is skk.Product:
        return {
            "type": "product",
            "factors": [kernel_node(kernel.k1, f"{where}.k1"), kernel_node(kernel.k2, f"{where}.k2")],
        }
    if t is ReflectiveSymmetric:
        axes = _check_axes(kernel.axes)
        return {
            "type": "reflective",
            "axes": list(axes),
            "center": _check_center(kernel.center, len(axes)).tolist(),
            "normalized": bool(kernel.normalized),
            "base_invariant": bool(kernel.kernel.is_stationary()),
            "kernel": kernel_node(kernel.kernel, f"{where}.kernel"),
        }
    if t is FoldedKernel:
        axes = _check_axes(kernel.axes)
        return {
            "type": "folded",
            "axes": list(axes),
            "center": _check_center(kernel.center, len(axes)).tolist(),
            "kernel": kernel_node(kernel.kernel, f"{where}.kernel"),
        }
    if t is OnAxes:
        return {"type": "on_axes", "axes": list(_check_axes(kernel.axes)), "kernel": kernel_node(kernel.kernel, where)}
    raise ExportError(
        f"{where}: kernel {t.__qualname__} has no exported form; export supports ConstantKernel, RBF, "
        "Matern (nu 0.5/1.5/2.5), ExpSineSquared, RationalQuadratic, DotProduct, Exponentiation, Sum, Product, "
        "ReflectiveSymmetric, FoldedKernel and OnAxes (every kernel a campaign configuration accepts)"
    )


def _scalar(value: Any, where: str, what: str) -> float:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size != 1:
        raise ExportError(f"{where}: {what} must be one number to be exported, got {arr.tolist()}")
    return float(arr[0])


# --------------------------------------------------------------------------- validation of a read node
def _number(node: Mapping[str, Any], key: str, where: str, positive: bool = True) -> float:
    value = node.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ExportError(f"{where}.{key} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise ExportError(f"{where}.{key} must be > 0, got {value!r}")
    return float(value)


def _axes(node: Mapping[str, Any], where: str, dim: int) -> list[int]:
    axes = node.get("axes")
    if (
        not isinstance(axes, list)
        or not axes
        or not all(isinstance(a, int) and not isinstance(a, bool) and 0 <= a < dim for a in axes)
        or len(set(axes)) != len(axes)
    ):
        raise ExportError(f"{where}.axes must be distinct input column indices in [0, {dim}), got {axes!r}")
    return list(axes)


def check_node(node: Any, dim: int, where: str = "kernel") -> None:
    """Validate a kernel node read from a file for inputs of dimension ``dim`` (ExportError naming the field)."""
    if not isinstance(node, Mapping) or node.get("type") not in NODE_FIELDS:
        kind = node.get("type") if isinstance(node, Mapping) else node
        raise ExportError(f"{where}: unknown kernel node type {kind!r}; known: {', '.join(NODE_FIELDS)}")
    kind = node["type"]
    fields, child = NODE_FIELDS[kind]
    allowed = {"type", *fields} | ({child} if child else set())
    extra = sorted(set(node) - allowed)
    if extra:
        raise ExportError(f"{where}: unknown field(s) {extra} in a {kind!r} node")
    if "length_scale" in fields:
        ls = node.get("length_scale")
        values = ls if isinstance(ls, list) else [ls]
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ExportError(f"{where}.length_scale must hold finite numbers > 0, got {ls!r}")
        if isinstance(ls, list) and len(ls) != dim:
            raise ExportError(f"{where}.length_scale has {len(ls)} entries for an input of dimension {dim}")
    for key in fields:
        if key in ("value", "periodicity", "alpha"):
            _number(node, key, where)
        elif key in ("sigma_0", "exponent"):
            _number(node, key, where, positive=False)
        elif key == "nu" and node.get("nu") not in _MATERN_NU:
            raise ExportError(f"{where}.nu must be 0.5, 1.5 or 2.5, got {node.get('nu')!r}")
        elif key in ("normalized", "base_invariant") and not isinstance(node.get(key), bool):
            raise ExportError(f"{where}.{key} must be true or false, got {node.get(key)!r}")
    if kind in ("reflective", "folded", "on_axes"):
        axes = _axes(node, where, dim)
        if kind != "on_axes":
            c = node.get("center")
            if not isinstance(c, list) or len(c) != len(axes):
                raise ExportError(f"{where}.center must list one position (m) per axis, got {c!r}")
            for x in c:
                if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                    raise ExportError(f"{where}.center must hold finite numbers (m), got {c!r}")
        check_node(node.get("kernel"), len(axes) if kind == "on_axes" else dim, f"{where}.kernel")
    elif child == "kernel":
        check_node(node.get("kernel"), dim, f"{where}.kernel")
    elif child is not None:
        parts = node.get(child)
        if not isinstance(parts, list) or len(parts) < 2:
            raise ExportError(f"{where}.{child} must list at least two kernel nodes")
        for i, part in enumerate(parts):
            check_node(part, dim, f"{where}.{child}[{i}]")


def node_types(node: Mapping[str, Any]) -> set[str]:
    """The node types used in a tree."""
    out = {str(node["type"])}
    _, child = NODE_FIELDS[node["type"]]
    if child == "kernel":
        out |= node_types(node["kernel"])
    elif child is not None:
        for part in node[child]:
            out |= node_types(part)
    return out


# --------------------------------------------------------------------------- NumPy evaluation
def _scaled_sq(x: Array, y: Array, ls: Any) -> Array:
    """Σ_i (x_i/ℓ_i − y_i/ℓ_i)² over the last axis, broadcasting the leading ones."""
    ell = np.asarray(ls, dtype=float)
    u, v = x / ell, y / ell
    shape = np.broadcast_shapes(u.shape[:-1], v.shape[:-1])
    s = np.zeros(shape)
    for i in range(u.shape[-1]):
        t = u[..., i] - v[..., i]
        s += t * t
    return s


def _reflect(node: Mapping[str, Any], x: Array) -> Array:
    rx = np.array(x, dtype=float, copy=True)
    for a, c in zip(node["axes"], node["center"]):
        rx[..., a] = 2.0 * c - x[..., a]
    return rx


def _weights(a: Array, s: Array) -> Array:
    w = np.zeros_like(s)
    ok = (s > 0.0) & (a > 0.0)
    w[ok] = np.sqrt(a[ok] / s[ok])
    return w


def _reflective_diag(node: Mapping[str, Any], z: Array) -> tuple[Array, Array]:
    base = node["kernel"]
    rz = _reflect(node, z)
    a = variance(base, z)
    if not node["base_invariant"]:
        a = 0.5 * (a + variance(base, rz))
    return a, a + cross(base, z, rz)


def cross(node: Mapping[str, Any], x: Array, y: Array) -> Array:
    """k(x, y) of a query x and a training input y, broadcasting the leading axes of x (…, n) and y (…, n)."""
    kind = node["type"]
    shape = np.broadcast_shapes(x.shape[:-1], y.shape[:-1])
    if kind == "constant":
        return np.full(shape, float(node["value"]))
    if kind == "rbf":
        return np.exp(-0.5 * _scaled_sq(x, y, node["length_scale"]))
    if kind == "matern":
        d = np.sqrt(_scaled_sq(x, y, node["length_scale"]))
        if node["nu"] == 0.5:
            return np.exp(-d)
        if node["nu"] == 1.5:
            k = d * math.sqrt(3)
            return (1.0 + k) * np.exp(-k)
        k = d * math.sqrt(5)
        return (1.0 + k + k**2 / 3.0) * np.exp(-k)
    if kind == "periodic":
        d = np.sqrt(_scaled_sq(x, y, 1.0))
        s = np.sin(np.pi / node["periodicity"] * d)
        return np.exp(-2 * (s / node["length_scale"]) ** 2)
    if kind == "rational_quadratic":
        d2 = _scaled_sq(x, y, 1.0)
        return (1 + d2 / (2 * node["alpha"] * node["length_scale"] ** 2)) ** -node["alpha"]
    if kind == "dot_product":
        return np.sum(x * y, axis=-1) + node["sigma_0"] ** 2
    if kind == "exponentiation":
        return cross(node["kernel"], x, y) ** node["exponent"]
    if kind == "sum":
        return _fold(node["terms"], lambda n: cross(n, x, y), np.add)
    if kind == "product":
        return _fold(node["factors"], lambda n: cross(n, x, y), np.multiply)
    if kind == "on_axes":
        return cross(node["kernel"], x[..., node["axes"]], y[..., node["axes"]])
    if kind == "folded":
        return cross(node["kernel"], _fold_positions(node, x), _fold_positions(node, y))
    if kind == "reflective":
        base = node["kernel"]
        ry = _reflect(node, y)
        if node["base_invariant"]:
            k = cross(base, x, y) + cross(base, x, ry)
        else:
            rx = _reflect(node, x)
            k = 0.5 * (cross(base, x, y) + cross(base, x, ry) + cross(base, rx, y) + cross(base, rx, ry))
        if node["normalized"]:
            k = k * (_weights(*_reflective_diag(node, x)) * _weights(*_reflective_diag(node, y)))
        return k
    raise ExportError(f"unknown kernel node type {kind!r}")  # check_node refuses it first


def variance(node: Mapping[str, Any], x: Array) -> Array:
    """The prior variance k(x, x), shape x.shape[:-1]."""
    kind = node["type"]
    shape = x.shape[:-1]
    if kind == "constant":
        return np.full(shape, float(node["value"]))
    if kind in ("rbf", "matern", "periodic", "rational_quadratic"):
        return np.ones(shape)
    if kind == "dot_product":
        return np.sum(x * x, axis=-1) + node["sigma_0"] ** 2
    if kind == "exponentiation":
        return variance(node["kernel"], x) ** node["exponent"]
    if kind == "sum":
        return _fold(node["terms"], lambda n: variance(n, x), np.add)
    if kind == "product":
        return _fold(node["factors"], lambda n: variance(n, x), np.multiply)
    if kind == "on_axes":
        return variance(node["kernel"], x[..., node["axes"]])
    if kind == "folded":
        return variance(node["kernel"], _fold_positions(node, x))
    if kind == "reflective":
        a, s = _reflective_diag(node, x)
        return s * _weights(a, s) ** 2 if node["normalized"] else s
    raise ExportError(f"unknown kernel node type {kind!r}")


def _fold(parts: list[Any], each: Callable[[Any], Array], op: Callable[[Array, Array], Array]) -> Array:
    out = each(parts[0])
    for part in parts[1:]:
        out = op(out, each(part))
    return out


def _fold_positions(node: Mapping[str, Any], x: Array) -> Array:
    fx = np.array(x, dtype=float, copy=True)
    for a, c in zip(node["axes"], node["center"]):
        fx[..., a] = c + np.abs(x[..., a] - c)
    return fx
