"""The JSON export document (docs/deployment.md, 'The JSON schema'): building it, its content hash, reading it back.

The document holds everything needed to evaluate θ(p), its posterior variance and f without gpff:
the domain, the basis, K_mfc, and per parameter its kernel as a tree of plain nodes
(:mod:`gpff.export._kernels`), the unique training inputs, the weights α, the prior mean and the
Cholesky factor of the training covariance.

**Content hash.** ``content_sha256`` is the SHA-256 of the document without that field, serialised
canonically: Python's ``json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
allow_nan=False)`` (floats in their shortest round-trip form), encoded as UTF-8. The file itself
may be indented in any way; the hash is over the canonical form.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from gpff.export._kernels import ExportError, check_node, kernel_node

#: The ``schema`` field of every export document.
SCHEMA = "gpff-feedforward-model"
#: The schema version this gpff writes and reads.
SCHEMA_VERSION = 1
#: The largest number of position axes an export holds (the C flags use one bit per axis).
MAX_DIM = 15

_HASH_KEY = "content_sha256"


def canonical_bytes(document: Mapping[str, Any]) -> bytes:
    """The canonical serialisation the content hash is computed over (the document without its hash)."""
    body = {k: v for k, v in document.items() if k != _HASH_KEY}
    return json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False).encode("utf-8")


def content_hash(document: Mapping[str, Any]) -> str:
    """SHA-256 (64 lowercase hex digits) of :func:`canonical_bytes`."""
    return hashlib.sha256(canonical_bytes(document)).hexdigest()


def _term(term: Any, index: int) -> dict[str, Any]:
    if not isinstance(term.function, str):
        raise ExportError(
            f"basis column {index} ({term.label!r}) uses a Python callable as ψ, which cannot be exported; "
            "use one of the named functions identity, sign, abs"
        )
    return {
        "index": index,
        "axis": int(term.axis),
        "source_axis": int(term.source),
        "order": int(term.order),
        "function": term.function,
        "name": term.label,
        "unit": term.parameter_unit,
    }


def build_document(feedforward: Any) -> dict[str, Any]:
    """The export document of a :class:`gpff.feedforward.PositionDependentFeedforward` (with its hash).

    Raises
    ------
    ExportError
        A kernel, a basis function or a K_mfc without an exported form, a model of more than
        :data:`MAX_DIM` position axes, or no domain.
    """
    from gpff import __version__

    ff = feedforward
    model, basis = ff.model, ff.basis
    if not hasattr(model, "_factors") or not hasattr(model, "kernels_"):
        raise ExportError("the model must be a fitted gpff.gp.ParameterModel (an exported model is exported already)")
    if ff.k_mfc is not None:
        raise ExportError(
            "a K_mfc(p) callable cannot be exported; fold the motor-constant ratio into the learned θ "
            "(as a campaign does) and export with k_mfc=None"
        )
    domain = ff.operating_range
    if domain is None:
        raise ExportError("the feedforward has no domain; give domain=[[low, high], ...] (m), C clamps to it")
    d = ff.dim
    if d > MAX_DIM:
        raise ExportError(f"the model has {d} position axes; an export holds at most {MAX_DIM}")
    data = model.data_
    parameters = []
    for col in range(model.n_parameters_):
        factor = model._factors[col]
        term = basis.terms[col]
        parameters.append(
            {
                "index": col,
                "name": term.label,
                "unit": term.parameter_unit,
                "kernel": kernel_node(model.kernels_[col], f"parameter {col} ({term.label})"),
                "noise_variance": float(model.noise_variance_[col]),
                "prior_mean": float(factor.mean),
                "training_positions": data.positions.tolist(),
                "training_counts": [int(c) for c in data.counts],
                "training_means": data.means[:, col].tolist(),
                "alpha": factor.alpha.tolist(),
                "cholesky": np.tril(factor.chol).tolist(),
            }
        )
    doc: dict[str, Any] = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "gpff_version": __version__,
        "campaign_id": ff.campaign_id,
        "units": {"position": "m", "reference": "m", "time": "s", "force": "N", "k_mfc": "1"},
        "domain": {"lower": domain[:, 0].tolist(), "upper": domain[:, 1].tolist()},
        "ts": ff.ts,
        "basis": {
            "n_axes": basis.axes,
            "time_shift": float(basis.time_shift),
            "terms": [_term(t, i) for i, t in enumerate(basis.terms)],
        },
        "position_axes": list(ff._map),
        "k_mfc": {
            "values": [1.0] * basis.axes,
            "note": "constant 1 per force channel: the learned θ(p) already holds the motor-constant ratio",
        },
        "parameters": parameters,
    }
    doc[_HASH_KEY] = content_hash(doc)
    return doc


# --------------------------------------------------------------------------- reading
def _matrix(value: Any, where: str, shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ExportError(f"{where} must be an array of numbers") from None
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise ExportError(f"{where} must be a finite array of shape {list(shape)}, got shape {list(arr.shape)}")
    return arr


def read_document(path: str | Path) -> dict[str, Any]:
    """Read and check an export file: schema, version, content hash, then every field (ExportError otherwise)."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ExportError(f"{path} is not a JSON document ({exc}); export the model again") from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise ExportError(f"{path} is not a gpff feedforward export (its 'schema' field is not {SCHEMA!r})")
    version = doc.get("schema_version")
    if version != SCHEMA_VERSION:
        raise ExportError(
            f"{path} has schema_version {version!r}, but this gpff reads schema_version {SCHEMA_VERSION} only; "
            "export the model again with this gpff (or read it with the gpff that wrote it)"
        )
    stated, actual = doc.get(_HASH_KEY), content_hash(doc)
    if stated != actual:
        raise ExportError(
            f"{path}: content hash mismatch (the file states {str(stated)[:16]}…, its content hashes to "
            f"{actual[:16]}…): it was edited or damaged after export; export the model again"
        )
    check_document(doc, str(path))
    return doc


def check_document(doc: Mapping[str, Any], where: str) -> None:
    """Every field of a (hash-checked) document is present and consistent."""
    try:
        lower = _matrix(doc["domain"]["lower"], "domain.lower", (len(doc["domain"]["lower"]),))
        d = lower.size
        upper = _matrix(doc["domain"]["upper"], "domain.upper", (d,))
        if d < 1 or d > MAX_DIM or np.any(upper <= lower):
            raise ExportError(f"domain must have 1 to {MAX_DIM} axes with lower < upper, got {lower}, {upper}")
        basis = doc["basis"]
        terms = basis["terms"]
        params = doc["parameters"]
        if not isinstance(terms, list) or not isinstance(params, list) or len(terms) != len(params) or not terms:
            raise ExportError("basis.terms and parameters must be non-empty lists of the same length")
        n_axes = basis["n_axes"]
        if not isinstance(n_axes, int) or n_axes < 1:
            raise ExportError(f"basis.n_axes must be a positive integer, got {n_axes!r}")
        for i, t in enumerate(terms):
            if t["function"] not in ("identity", "sign", "abs"):
                raise ExportError(f"basis.terms[{i}].function must be identity, sign or abs, got {t['function']!r}")
            for key in ("axis", "source_axis", "order"):
                if not isinstance(t[key], int) or t[key] < 0:
                    raise ExportError(f"basis.terms[{i}].{key} must be an integer >= 0, got {t[key]!r}")
            if t["axis"] >= n_axes or t["source_axis"] >= n_axes:
                raise ExportError(f"basis.terms[{i}] uses an axis >= basis.n_axes = {n_axes}")
        if not isinstance(basis["time_shift"], (int, float)) or not math.isfinite(basis["time_shift"]):
            raise ExportError("basis.time_shift must be a finite number of seconds")
        ts = doc["ts"]
        if ts is not None and (isinstance(ts, bool) or not isinstance(ts, (int, float)) or not 0 < ts < math.inf):
            raise ExportError(f"ts must be a positive number of seconds or null, got {ts!r}")
        _matrix(doc["k_mfc"]["values"], "k_mfc.values", (n_axes,))
        pa = doc["position_axes"]
        if not isinstance(pa, list) or len(pa) != n_axes or any(a is not None and not 0 <= a < d for a in pa):
            raise ExportError(f"position_axes must list, per reference axis, a position axis in [0, {d}) or null")
        for i, p in enumerate(params):
            w = f"parameters[{i}]"
            check_node(p["kernel"], d, f"{w}.kernel")
            n = len(p["training_positions"])
            if n < 1:
                raise ExportError(f"{w}.training_positions must hold at least one position")
            _matrix(p["training_positions"], f"{w}.training_positions", (n, d))
            _matrix(p["training_means"], f"{w}.training_means", (n,))
            _matrix(p["alpha"], f"{w}.alpha", (n,))
            L = _matrix(p["cholesky"], f"{w}.cholesky", (n, n))
            if np.any(np.diag(L) <= 0) or np.any(np.triu(L, 1) != 0):
                raise ExportError(f"{w}.cholesky must be lower triangular with a positive diagonal")
            counts = p["training_counts"]
            if (
                not isinstance(counts, list)
                or len(counts) != n
                or not all(isinstance(c, int) and c > 0 for c in counts)
            ):
                raise ExportError(f"{w}.training_counts must list one positive integer per training position")
            for key in ("noise_variance", "prior_mean"):
                v = p[key]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ExportError(f"{w}.{key} must be a finite number")
    except ExportError as exc:
        raise ExportError(f"{where}: {exc}") from None
    except (KeyError, TypeError, IndexError) as exc:
        raise ExportError(
            f"{where}: a required field is missing or of the wrong kind ({type(exc).__name__}: {exc}); "
            "the file is not a complete export: export the model again"
        ) from None
