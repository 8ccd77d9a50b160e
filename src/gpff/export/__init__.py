"""Export a learned feedforward to real-time targets: a versioned JSON document and portable C99.

- :func:`build_document` / :func:`write_json`: the JSON export of a
  :class:`gpff.feedforward.PositionDependentFeedforward` (schema :data:`SCHEMA`, version
  :data:`SCHEMA_VERSION`, every field with its unit in docs/deployment.md): the domain, the basis,
  K_mfc, and per parameter the kernel (a tree of plain nodes), the training inputs, the weights
  α = (K_uu + σ² diag(1/m))⁻¹(ȳ − μ), the prior mean and the Cholesky factor, under a SHA-256
  content hash;
- :func:`load_json`: read one back (schema, version and hash checked) as an :class:`ExportedModel`
  that reproduces :meth:`gpff.gp.ParameterModel.predict` without scikit-learn;
- :func:`c_sources` / :func:`write_c`: a C99 header and source evaluating θ_l(p), its posterior
  variance and one feedforward sample, with positions clamped into the domain and flagged.

Every kernel a campaign configuration accepts exports (rbf, matern, periodic, reflective, folded,
on_axes, sum, product and their variances); any other raises :class:`ExportError` naming it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from gpff.export._c import c_sources
from gpff.export._document import MAX_DIM, SCHEMA, SCHEMA_VERSION, build_document, canonical_bytes, content_hash
from gpff.export._evaluator import ExportedModel, load_json
from gpff.export._kernels import ExportError

__all__ = [
    "MAX_DIM",
    "SCHEMA",
    "SCHEMA_VERSION",
    "ExportError",
    "ExportedModel",
    "build_document",
    "c_sources",
    "canonical_bytes",
    "content_hash",
    "load_json",
    "write_c",
    "write_json",
]


def _write(path: Path, text: str, overwrite: bool) -> Path:
    from gpff.signals_io import atomic_write_bytes

    return atomic_write_bytes(path, text.encode("utf-8"), overwrite=overwrite)


def write_json(feedforward: Any, path: str | Path, *, overwrite: bool = False) -> Path:
    """Write the JSON export of ``feedforward`` to ``path`` (atomically; UTF-8, indented); returns the path."""
    doc = build_document(feedforward)
    return _write(Path(path), json.dumps(doc, indent=1, ensure_ascii=False, allow_nan=False) + "\n", overwrite)


def c_paths(path: str | Path) -> tuple[Path, Path]:
    """The header and source a C export to ``path`` writes: ``path`` with suffixes .h and .c (a given .c/.h is replaced)."""
    path = Path(path)
    base = path.with_suffix("") if path.suffix in (".c", ".h") else path
    return base.with_name(base.name + ".h"), base.with_name(base.name + ".c")


def write_c(feedforward: Any, path: str | Path, *, prefix: str = "gpff", overwrite: bool = False) -> tuple[Path, Path]:
    """Write the C export of ``feedforward``: ``<path>.h`` and ``<path>.c`` (see :func:`c_paths`); returns both."""
    doc = build_document(feedforward)
    h_path, c_path = c_paths(path)
    header, source = c_sources(doc, prefix, h_path.name)
    for p in (h_path, c_path):
        if p.exists() and not overwrite:
            raise FileExistsError(f"{p} already exists; remove it or choose another --out")
    return _write(h_path, header, overwrite), _write(c_path, source, overwrite)
