"""Portable C99 from an export document (docs/deployment.md, 'The C API'): a header and a source file.

No dynamic allocation, nothing beyond ``<math.h>`` (link with ``-lm``); compiles warning-free with
``gcc -std=c99 -Wall -Wextra -Werror -pedantic``. Every kernel node becomes two static functions,
``kc_<id>(x, y)`` (cross-covariance with a training input) and ``kd_<id>(x)`` (prior variance), written
to perform the operations of the NumPy evaluator in the same order.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from gpff.export._kernels import ExportError

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,30}\Z")


def _f(x: float) -> str:
    """A C double literal that reads back to exactly ``x`` (shortest round-trip repr)."""
    text = repr(float(x))
    return text if any(c in text for c in ".en") else text + ".0"


def _array(values: Any) -> str:
    flat = [_f(v) for v in values]
    lines = [", ".join(flat[i : i + 4]) for i in range(0, len(flat), 4)]
    return "{\n    " + ",\n    ".join(lines) + "\n}"


class _Emitter:
    """Generates the static kernel functions of one document."""

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self.chunks: list[str] = []
        self.count = 0

    def node(self, node: Mapping[str, Any], dim: int) -> int:
        """Emit the functions of ``node`` (and its children) for inputs of ``dim``; return its id."""
        kind = node["type"]
        i = self.count
        self.count += 1
        kc = f"static double kc_{i}(const double *x, const double *y)"
        kd = f"static double kd_{i}(const double *x)"
        out: list[str] = []
        if kind == "constant":
            value = node["value"]
            out.append(f"{kc}\n{{\n    (void)x;\n    (void)y;\n    return {_f(value)};\n}}\n")
            out.append(f"{kd}\n{{\n    (void)x;\n    return {_f(value)};\n}}\n")
        elif kind in ("rbf", "matern", "periodic", "rational_quadratic"):
            out.append(self._stationary(node, dim, kc))
            out.append(f"{kd}\n{{\n    (void)x;\n    return 1.0;\n}}\n")
        elif kind == "dot_product":
            s0 = _f(node["sigma_0"])
            out.append(
                f"{kc}\n{{\n    double s = 0.0;\n    int i;\n    for (i = 0; i < {dim}; ++i) {{\n"
                f"        s += x[i] * y[i];\n    }}\n    return s + {s0} * {s0};\n}}\n"
            )
            out.append(
                f"{kd}\n{{\n    double s = 0.0;\n    int i;\n    for (i = 0; i < {dim}; ++i) {{\n"
                f"        s += x[i] * x[i];\n    }}\n    return s + {s0} * {s0};\n}}\n"
            )
        elif kind == "exponentiation":
            c = self.node(node["kernel"], dim)
            e = _f(node["exponent"])
            out.append(f"{kc}\n{{\n    return pow(kc_{c}(x, y), {e});\n}}\n")
            out.append(f"{kd}\n{{\n    return pow(kd_{c}(x), {e});\n}}\n")
        elif kind in ("sum", "product"):
            parts = [self.node(p, dim) for p in node["terms" if kind == "sum" else "factors"]]
            op = " + " if kind == "sum" else " * "
            cross = f"kc_{parts[0]}(x, y)"
            diag = f"kd_{parts[0]}(x)"
            for p in parts[1:]:  # left to right, as the NumPy evaluator folds
                cross = f"({cross}{op}kc_{p}(x, y))"
                diag = f"({diag}{op}kd_{p}(x))"
            out.append(f"{kc}\n{{\n    return {cross};\n}}\n")
            out.append(f"{kd}\n{{\n    return {diag};\n}}\n")
        elif kind == "on_axes":
            axes = node["axes"]
            c = self.node(node["kernel"], len(axes))
            pick = "".join(f"    xs[{j}] = x[{a}];\n    ys[{j}] = y[{a}];\n" for j, a in enumerate(axes))
            out.append(
                f"{kc}\n{{\n    double xs[{len(axes)}], ys[{len(axes)}];\n{pick}    return kc_{c}(xs, ys);\n}}\n"
            )
            pick = "".join(f"    xs[{j}] = x[{a}];\n" for j, a in enumerate(axes))
            out.append(f"{kd}\n{{\n    double xs[{len(axes)}];\n{pick}    return kd_{c}(xs);\n}}\n")
        elif kind == "folded":
            c = self.node(node["kernel"], dim)
            out.append(self._map_fn(f"fold_{i}", node, dim, lambda a, cc: f"{cc} + fabs(x[{a}] - {cc})"))
            out.append(
                f"{kc}\n{{\n    double fx[{dim}], fy[{dim}];\n    fold_{i}(x, fx);\n    fold_{i}(y, fy);\n"
                f"    return kc_{c}(fx, fy);\n}}\n"
            )
            out.append(f"{kd}\n{{\n    double fx[{dim}];\n    fold_{i}(x, fx);\n    return kd_{c}(fx);\n}}\n")
        elif kind == "reflective":
            out.extend(self._reflective(node, dim, i, kc, kd))
        else:  # check_node refuses unknown types before
            raise ExportError(f"kernel node type {kind!r} has no C form")
        self.chunks.extend(out)
        return i

    @staticmethod
    def _map_fn(name: str, node: Mapping[str, Any], dim: int, expr: Any) -> str:
        body = "".join(f"    out[{a}] = {expr(a, _f(c))};\n" for a, c in zip(node["axes"], node["center"]))
        return (
            f"static void {name}(const double *x, double *out)\n{{\n    int i;\n"
            f"    for (i = 0; i < {dim}; ++i) {{\n        out[i] = x[i];\n    }}\n{body}}}\n"
        )

    @staticmethod
    def _stationary(node: Mapping[str, Any], dim: int, kc: str) -> str:
        kind = node["type"]
        if kind in ("rbf", "matern"):
            ls = node["length_scale"]
            ell = ls if isinstance(ls, list) else [ls] * dim
            head = (
                f"    static const double ls[{dim}] = {{{', '.join(_f(v) for v in ell)}}};\n"
                f"    double s = 0.0, t;\n    int i;\n    for (i = 0; i < {dim}; ++i) {{\n"
                "        t = x[i] / ls[i] - y[i] / ls[i];\n        s += t * t;\n    }\n"
            )
        else:
            head = (
                f"    double s = 0.0, t;\n    int i;\n    for (i = 0; i < {dim}; ++i) {{\n"
                "        t = x[i] - y[i];\n        s += t * t;\n    }\n"
            )
        if kind == "rbf":
            tail = "    return exp(-0.5 * s);\n"
        elif kind == "matern":
            nu = node["nu"]
            if nu == 0.5:
                tail = "    return exp(-sqrt(s));\n"
            elif nu == 1.5:
                tail = "    t = sqrt(s) * sqrt(3.0);\n    return (1.0 + t) * exp(-t);\n"
            else:
                tail = "    t = sqrt(s) * sqrt(5.0);\n    return (1.0 + t + t * t / 3.0) * exp(-t);\n"
        elif kind == "periodic":
            tail = (
                f"    t = sin(GPFF_PI_ / {_f(node['periodicity'])} * sqrt(s)) / {_f(node['length_scale'])};\n"
                "    return exp(-2.0 * (t * t));\n"
            )
        else:
            alpha, scale = _f(node["alpha"]), _f(node["length_scale"])
            tail = f"    return pow(1.0 + s / (2.0 * {alpha} * ({scale} * {scale})), -{alpha});\n"
        return f"{kc}\n{{\n{head}{tail}}}\n"

    def _reflective(self, node: Mapping[str, Any], dim: int, i: int, kc: str, kd: str) -> list[str]:
        c = self.node(node["kernel"], dim)
        out = [self._map_fn(f"refl_{i}", node, dim, lambda a, cc: f"2.0 * {cc} - x[{a}]")]
        a_expr = f"kd_{c}(z)" if node["base_invariant"] else f"0.5 * (kd_{c}(z) + kd_{c}(rz))"
        out.append(
            f"static void sd_{i}(const double *z, double *a, double *s)\n{{\n    double rz[{dim}];\n"
            f"    refl_{i}(z, rz);\n    *a = {a_expr};\n    *s = *a + kc_{c}(z, rz);\n}}\n"
        )
        if node["normalized"]:
            out.append(
                f"static double w_{i}(const double *z)\n{{\n    double a, s;\n    sd_{i}(z, &a, &s);\n"
                "    return (s > 0.0 && a > 0.0) ? sqrt(a / s) : 0.0;\n}\n"
            )
        if node["base_invariant"]:
            body = f"    double ry[{dim}], k;\n    refl_{i}(y, ry);\n    k = kc_{c}(x, y) + kc_{c}(x, ry);\n"
        else:
            body = (
                f"    double rx[{dim}], ry[{dim}], k;\n    refl_{i}(x, rx);\n    refl_{i}(y, ry);\n"
                f"    k = 0.5 * (kc_{c}(x, y) + kc_{c}(x, ry) + kc_{c}(rx, y) + kc_{c}(rx, ry));\n"
            )
        if node["normalized"]:
            body += f"    k = k * (w_{i}(x) * w_{i}(y));\n"
        out.append(f"{kc}\n{{\n{body}    return k;\n}}\n")
        if node["normalized"]:
            diag = (
                f"    double a, s, w;\n    sd_{i}(x, &a, &s);\n    w = (s > 0.0 && a > 0.0) ? sqrt(a / s) : 0.0;\n"
                "    return s * (w * w);\n"
            )
        else:
            diag = f"    double a, s;\n    sd_{i}(x, &a, &s);\n    return s;\n"
        out.append(f"{kd}\n{{\n{diag}}}\n")
        return out


def c_sources(document: Mapping[str, Any], prefix: str = "gpff", header_name: str | None = None) -> tuple[str, str]:
    """The header and the source text of a checked export document.

    Parameters
    ----------
    document
        An export document (:func:`gpff.export.build_document` or read by :func:`gpff.export.load_json`).
    prefix
        Prefix of every public C name (a C identifier of at most 31 characters); macros use it in
        upper case.
    header_name
        The header's file name, for the source's ``#include`` (default ``<prefix>.h``).
    """
    if not isinstance(prefix, str) or not _IDENTIFIER.match(prefix):
        raise ExportError(f"prefix must be a C identifier (letters, digits, _; at most 31 characters), got {prefix!r}")
    P, M = prefix, prefix.upper()
    header_name = header_name or f"{prefix}.h"
    lower, upper = document["domain"]["lower"], document["domain"]["upper"]
    d = len(lower)
    params = document["parameters"]
    terms = document["basis"]["terms"]
    n_axes = int(document["basis"]["n_axes"])
    max_order = max(int(t["order"]) for t in terms)
    kmfc = document["k_mfc"]["values"]
    banner = (
        f"/* Generated by gpff {document['gpff_version']} ('gpff campaign export --format c'): do not edit.\n"
        f" * Campaign: {document.get('campaign_id') or '(none recorded)'}\n"
        f" * Export content SHA-256: {document['content_sha256']}\n"
        f" * Position-dependent feedforward f = K_mfc * Psi(r) theta(p): {len(params)} parameter GP(s) over a\n"
        f" * {d}-D domain (m), {n_axes} force channel(s) (N). C99, no dynamic allocation, only <math.h>.\n"
        " * API and units: docs/deployment.md of gpff. */\n"
    )
    guard = f"{M}_H_"
    names = "".join(f" *   {t['index']}: {t['name']} [{t['unit']}] on axis {t['axis']}\n" for t in terms)
    header = (
        f"{banner}#ifndef {guard}\n#define {guard}\n\n"
        f"#define {M}_DIM {d}                 /* position axes d */\n"
        f"#define {M}_N_PARAMETERS {len(params)}        /* parameters n_theta */\n"
        f"#define {M}_N_AXES {n_axes}              /* force channels (and reference axes) */\n"
        f"#define {M}_MAX_ORDER {max_order}           /* highest reference derivative the basis uses */\n"
        f"#define {M}_FLAG_NOT_FINITE 0x8000u  /* a coordinate was NaN (replaced by the domain centre) */\n"
        f"#define {M}_FLAG_BAD_INDEX 0x4000u   /* {P}_parameter: index out of range */\n\n"
        "/* Parameters (index: name [unit] on force channel):\n" + names + " */\n\n"
        f"extern const char {P}_content_sha256[65];\n"
        f"extern const double {P}_lower[{M}_DIM];  /* domain, m */\n"
        f"extern const double {P}_upper[{M}_DIM];\n\n"
        "/* Clamp p (m) into the domain: q = clamped position; returns flags (bit a set: coordinate a was\n"
        f" * outside [lower, upper] or not finite and was clamped; {M}_FLAG_NOT_FINITE for a NaN). */\n"
        f"unsigned {P}_clamp(const double p[{M}_DIM], double q[{M}_DIM]);\n\n"
        "/* theta[l] = posterior mean of parameter l at the clamped p (its unit), variance[l] its posterior\n"
        " * variance (unit^2; pass NULL to skip, which is faster). Returns the clamp flags. */\n"
        f"unsigned {P}_theta(const double p[{M}_DIM], double theta[{M}_N_PARAMETERS], double *variance);\n\n"
        "/* One parameter: *theta (and *variance unless NULL) of parameter l; returns the clamp flags, or\n"
        f" * {M}_FLAG_BAD_INDEX (outputs 0) for l outside [0, {M}_N_PARAMETERS). */\n"
        f"unsigned {P}_parameter(int l, const double p[{M}_DIM], double *theta, double *variance);\n\n"
        "/* One feedforward sample f[a] (N) at position p (m) from the reference derivatives of this sample:\n"
        f" * derivatives[a * ({M}_MAX_ORDER + 1) + n] = n-th time derivative of reference axis a (m/s^n).\n"
        " * Returns the clamp flags. */\n"
        f"unsigned {P}_feedforward(const double p[{M}_DIM], const double derivatives[{M}_N_AXES * ({M}_MAX_ORDER + 1)],\n"
        f"    double f[{M}_N_AXES]);\n\n#endif /* {guard} */\n"
    )
    em = _Emitter(P)
    roots = [em.node(p["kernel"], d) for p in params]
    data: list[str] = []
    fns: list[str] = []
    for l, (p, root) in enumerate(zip(params, roots)):
        n = len(p["training_positions"])
        flat_u = [x for row in p["training_positions"] for x in row]
        flat_l = [x for row in p["cholesky"] for x in row]
        data.append(
            f"/* parameter {l}: {p['name']} [{p['unit']}], {n} training position(s) */\n"
            f"static const double u_{l}[{n * d}] = {_array(flat_u)};\n"
            f"static const double alpha_{l}[{n}] = {_array(p['alpha'])};\n"
            f"static const double chol_{l}[{n * n}] = {_array(flat_l)};\n"
        )
        fns.append(
            f"static double theta_{l}(const double *x, double *variance)\n{{\n"
            f"    double k[{n}], mean = 0.0;\n    int i, j;\n"
            f"    for (i = 0; i < {n}; ++i) {{\n        k[i] = kc_{root}(x, &u_{l}[i * {d}]);\n"
            f"        mean += k[i] * alpha_{l}[i];\n    }}\n"
            "    if (variance) {\n        double v, vv = 0.0;\n"
            f"        for (i = 0; i < {n}; ++i) {{\n            v = k[i];\n"
            f"            for (j = 0; j < i; ++j) {{\n                v -= chol_{l}[i * {n} + j] * k[j];\n            }}\n"
            f"            k[i] = v / chol_{l}[i * {n} + i];\n            vv += k[i] * k[i];\n        }}\n"
            f"        v = kd_{root}(x) - vv;\n        *variance = v > 0.0 ? v : 0.0;\n    }}\n"
            f"    return {_f(p['prior_mean'])} + mean;\n}}\n"
        )
    center = [0.5 * (a + b) for a, b in zip(lower, upper)]
    cases = "".join(
        f"    case {l}:\n        *theta = theta_{l}(q, variance);\n        break;\n" for l in range(len(params))
    )
    terms_code = "".join(
        f"    f[{t['axis']}] += "
        + {
            "identity": f"derivatives[{t['source_axis'] * (max_order + 1) + t['order']}]",
            "sign": f"sgn(derivatives[{t['source_axis'] * (max_order + 1) + t['order']}])",
            "abs": f"fabs(derivatives[{t['source_axis'] * (max_order + 1) + t['order']}])",
        }[t["function"]]
        + f" * theta[{t['index']}];\n"
        for t in terms
    )
    uses_sign = any(t["function"] == "sign" for t in terms)
    sgn = (
        "static double sgn(double x)\n{\n    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : (x == 0.0 ? 0.0 : x));\n}\n\n"
        if uses_sign
        else ""
    )
    source = (
        f'{banner}#include <math.h>\n#include <stddef.h>\n\n#include "{header_name}"\n\n'
        "#define GPFF_PI_ 3.141592653589793\n\n"
        f'const char {P}_content_sha256[65] = "{document["content_sha256"]}";\n'
        f"const double {P}_lower[{M}_DIM] = {_array(lower)};\n"
        f"const double {P}_upper[{M}_DIM] = {_array(upper)};\n"
        f"static const double center_[{M}_DIM] = {_array(center)};\n"
        f"static const double kmfc_[{M}_N_AXES] = {_array(kmfc)};\n\n"
        + "\n".join(data)
        + "\n"
        + "\n".join(em.chunks)
        + "\n"
        + "\n".join(fns)
        + "\n"
        + sgn
        + f"unsigned {P}_clamp(const double p[{M}_DIM], double q[{M}_DIM])\n{{\n    unsigned flags = 0u;\n    int a;\n"
        f"    for (a = 0; a < {M}_DIM; ++a) {{\n"
        f"        if (p[a] != p[a]) {{\n            q[a] = center_[a];\n"
        f"            flags |= (1u << a) | {M}_FLAG_NOT_FINITE;\n"
        f"        }} else if (p[a] < {P}_lower[a]) {{\n            q[a] = {P}_lower[a];\n            flags |= 1u << a;\n"
        f"        }} else if (p[a] > {P}_upper[a]) {{\n            q[a] = {P}_upper[a];\n            flags |= 1u << a;\n"
        "        } else {\n            q[a] = p[a];\n        }\n    }\n    return flags;\n}\n\n"
        f"unsigned {P}_parameter(int l, const double p[{M}_DIM], double *theta, double *variance)\n{{\n"
        f"    double q[{M}_DIM];\n    unsigned flags = {P}_clamp(p, q);\n    switch (l) {{\n{cases}"
        f"    default:\n        *theta = 0.0;\n        if (variance) {{\n            *variance = 0.0;\n        }}\n"
        f"        return {M}_FLAG_BAD_INDEX;\n    }}\n    return flags;\n}}\n\n"
        f"unsigned {P}_theta(const double p[{M}_DIM], double theta[{M}_N_PARAMETERS], double *variance)\n{{\n"
        f"    double q[{M}_DIM];\n    unsigned flags = {P}_clamp(p, q);\n"
        + "".join(f"    theta[{l}] = theta_{l}(q, variance ? &variance[{l}] : NULL);\n" for l in range(len(params)))
        + "    return flags;\n}\n\n"
        f"unsigned {P}_feedforward(const double p[{M}_DIM], const double derivatives[{M}_N_AXES * ({M}_MAX_ORDER + 1)],\n"
        f"    double f[{M}_N_AXES])\n{{\n    double theta[{M}_N_PARAMETERS];\n    int a;\n"
        f"    unsigned flags = {P}_theta(p, theta, NULL);\n"
        f"    for (a = 0; a < {M}_N_AXES; ++a) {{\n        f[a] = 0.0;\n    }}\n{terms_code}"
        f"    for (a = 0; a < {M}_N_AXES; ++a) {{\n        f[a] = kmfc_[a] * f[a];\n    }}\n    return flags;\n}}\n"
    )
    return header, source
