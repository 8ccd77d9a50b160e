"""The evaluator of a JSON export: θ(p), its posterior std and f from the document alone (NumPy and SciPy).

It reproduces :meth:`gpff.gp.ParameterModel.predict` of the exported model (mean and std, to 1e-12
relative in the tests) without scikit-learn's kernels: every kernel is evaluated from its node
(:mod:`gpff.export._kernels`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from gpff.export._document import read_document
from gpff.export._kernels import cross, variance

Array = NDArray[np.float64]

#: Query positions evaluated at once (bounds the temporaries: chunk × n_u × d doubles).
_CHUNK = 32768

_PSI: dict[str, Callable[[float], float]] = {"identity": lambda x: x, "sign": np.sign, "abs": np.abs}


class ExportedModel:
    """θ(p) of an export document: the ``predict`` of :class:`gpff.gp.ParameterModel`, and f.

    Attributes
    ----------
    document : dict
        The checked document.
    n_parameters_ : int
        nθ.
    n_features_in_ : int
        Number of position axes d.
    lower, upper : ndarray, shape (d,)
        The domain, m.
    """

    def __init__(self, document: Mapping[str, Any]) -> None:
        self.document = dict(document)
        self.lower = np.asarray(document["domain"]["lower"], dtype=float)
        self.upper = np.asarray(document["domain"]["upper"], dtype=float)
        self.n_features_in_ = int(self.lower.size)
        self._params = [
            {
                "kernel": p["kernel"],
                "U": np.asarray(p["training_positions"], dtype=float),
                "alpha": np.asarray(p["alpha"], dtype=float),
                "L": np.asarray(p["cholesky"], dtype=float),
                "mean": float(p["prior_mean"]),
            }
            for p in document["parameters"]
        ]
        self.n_parameters_ = len(self._params)
        self._terms = document["basis"]["terms"]
        self._kmfc = np.asarray(document["k_mfc"]["values"], dtype=float)
        self.n_axes = int(document["basis"]["n_axes"])
        self.max_order = max(int(t["order"]) for t in self._terms)

    @property
    def campaign_id(self) -> str | None:
        """The campaign the model was learned in (None if not recorded)."""
        return self.document.get("campaign_id")

    @property
    def content_sha256(self) -> str:
        """The document's content hash."""
        return str(self.document["content_sha256"])

    def _positions(self, positions: ArrayLike) -> Array:
        X = np.asarray(positions, dtype=float)
        d = self.n_features_in_
        if X.ndim == 1 and d == 1:
            X = X[:, None]
        if X.ndim != 2 or X.shape[1] != d or not np.all(np.isfinite(X)):
            raise ValueError(f"positions must be finite (n, {d}) m, got shape {X.shape}")
        return X

    def clamp(self, positions: ArrayLike) -> tuple[Array, NDArray[np.bool_]]:
        """Positions clamped into the domain (n, d) m, and which coordinates were outside (n, d)."""
        X = self._positions(positions)
        outside = (X < self.lower) | (X > self.upper)
        return np.clip(X, self.lower, self.upper), outside

    def predict(self, positions: ArrayLike, return_std: bool = False, return_cov: bool = False):
        """Posterior mean (n, nθ), std (n, nθ) with ``return_std`` and covariance (nθ, n, n) with ``return_cov``
        (unit²), returned as :meth:`gpff.gp.ParameterModel.predict` returns them.

        Positions (n, d) in m are evaluated as given (not clamped: see :meth:`clamp`). The covariance, of
        every pair of the n positions, is for a few thousand positions at most (n × n per parameter): what
        the feedforward's draws along a trajectory ask for (their knots).
        """
        X = self._positions(positions)
        if not return_cov:
            return self._mean_std(X, return_std)
        if X.shape[0] > MAX_COV_POSITIONS:
            raise ValueError(
                f"return_cov for {X.shape[0]} positions would hold {X.shape[0]}² values per parameter; "
                f"ask for at most {MAX_COV_POSITIONS} positions (or return_std for the variances alone)"
            )
        cov = np.empty((self.n_parameters_, X.shape[0], X.shape[0]))
        for c, p in enumerate(self._params):
            Ks = cross(p["kernel"], X[:, None, :], p["U"][None, :, :])  # (n, n_u)
            V = scipy.linalg.solve_triangular(p["L"], Ks.T, lower=True, check_finite=False)
            C = cross(p["kernel"], X[:, None, :], X[None, :, :]) - V.T @ V
            cov[c] = 0.5 * (C + C.T)
        out = self._mean_std(X, return_std)
        return (*out, cov) if isinstance(out, tuple) else (out, cov)

    def _mean_std(self, X: Array, return_std: bool):
        n = X.shape[0]
        mean = np.empty((n, self.n_parameters_))
        std = np.empty((n, self.n_parameters_)) if return_std else None
        for start in range(0, n, _CHUNK):
            block = X[start : start + _CHUNK]
            for c, p in enumerate(self._params):
                Ks = cross(p["kernel"], block[:, None, :], p["U"][None, :, :])  # (n, n_u)
                mean[start : start + block.shape[0], c] = p["mean"] + Ks @ p["alpha"]
                if std is not None:
                    V = scipy.linalg.solve_triangular(p["L"], Ks.T, lower=True, check_finite=False)
                    var = variance(p["kernel"], block) - np.einsum("ij,ij->j", V, V)
                    std[start : start + block.shape[0], c] = np.sqrt(np.clip(var, 0.0, None))
        return (mean, std) if std is not None else mean

    def feedforward_sample(self, position: ArrayLike, derivatives: ArrayLike) -> Array:
        """f (n_axes,) in N for one sample: θ̄ at ``position`` (d,) m and the reference derivatives there.

        ``derivatives[a, n]`` is the n-th time derivative of reference axis a, m/sⁿ, shape
        (n_axes, max_order + 1) -- what the generated C function takes.
        """
        D = np.asarray(derivatives, dtype=float).reshape(self.n_axes, self.max_order + 1)
        theta = self.predict(np.asarray(position, dtype=float).reshape(1, -1))[0]
        f = np.zeros(self.n_axes)
        for t, th in zip(self._terms, theta):
            f[t["axis"]] += _PSI[t["function"]](D[t["source_axis"], t["order"]]) * th
        return self._kmfc * f

    def basis(self) -> Any:
        """The :class:`gpff.basis.Basis` of the document."""
        from gpff.basis import Basis, Term

        b = self.document["basis"]
        terms = tuple(
            Term(t["order"], t["function"], t["axis"], t["source_axis"], name=t["name"], unit=t["unit"])
            for t in b["terms"]
        )
        return Basis(terms, n_axes=b["n_axes"], time_shift=b["time_shift"])

    def feedforward(self) -> Any:
        """A :class:`gpff.feedforward.PositionDependentFeedforward` on this model (K_mfc as exported: 1)."""
        from gpff.feedforward import PositionDependentFeedforward

        return PositionDependentFeedforward(
            self,
            self.basis(),
            domain=np.column_stack([self.lower, self.upper]),
            ts=self.document.get("ts"),
            position_axes=self.document["position_axes"],
            campaign_id=self.campaign_id,
        )


#: Most positions :meth:`ExportedModel.predict` gives a joint covariance of (n × n per parameter).
MAX_COV_POSITIONS = 4096


def load_json(path: str | Path) -> ExportedModel:
    """Read an export file (schema, version and content hash checked) as an :class:`ExportedModel`.

    Raises
    ------
    ExportError
        Another schema or schema version, a wrong content hash, or a missing or malformed field.
    """
    return ExportedModel(read_document(path))
