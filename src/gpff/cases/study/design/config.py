"""Configuration of the design study (docs/design-study.md): CS1's set-up, the number of runs, the seed."""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from gpff.cases.cs1.config import CS1Config
from gpff.cases.study.design.choices import DEFAULT_RUNS, KERNEL_KINDS, MAX_RUNS, QUICK_RUNS, VARIANTS
from gpff.design import equidistant_design

__all__ = ["DesignStudyConfig"]

Array = NDArray[np.float64]


def _integer(value: object, name: str, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    if high is not None and int(value) > high:
        raise ValueError(f"{name} must be at most {high}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class DesignStudyConfig:
    """What the design study runs: CS1's set-up, repeated over ``runs`` noise realisations.

    Parameters
    ----------
    cs1
        The case study (beam, reference, ILC, noise ``noise_std`` in m, candidates, start, number of
        positions, GP restarts, evaluation positions); ``cs1.seed`` only seeds the noise of the
        reference local-ILCBF curve of the evaluation sweep.
    runs
        Monte-Carlo runs, 1 … :data:`~gpff.cases.study.design.choices.MAX_RUNS`.
    seed
        Root seed of the runs: run r draws its noise and its GP-restart seed from
        ``numpy.random.SeedSequence(seed).spawn(runs)[r]`` (:mod:`gpff.cases.study.design.runs`).
    """

    cs1: CS1Config = field(default_factory=CS1Config)
    runs: int = DEFAULT_RUNS
    seed: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.cs1, CS1Config):
            raise ValueError(f"cs1 must be a CS1Config, got {type(self.cs1).__name__}")
        object.__setattr__(self, "runs", _integer(self.runs, "runs", 1, MAX_RUNS))
        object.__setattr__(self, "seed", _integer(self.seed, "seed", 0))
        orders = tuple(int(k) for k in self.cs1.basis_orders)
        if 2 not in orders or 4 not in orders:
            raise ValueError(f"cs1.basis_orders must contain 2 (acceleration) and 4 (snap), got {orders}")
        lo, hi = self.cs1.beam.domain
        if not lo <= -self.cs1.design_start <= hi:
            raise ValueError(f"the mirror of cs1.design_start ({-self.cs1.design_start} m) must lie on the beam")

    @property
    def variants(self) -> tuple[str, ...]:
        """The compared variants ``<design>_<kernel>``, in the order of the report."""
        return VARIANTS

    @property
    def acceleration_column(self) -> int:
        """Column of k_fa (basis order 2) in θ."""
        return list(self.cs1.basis_orders).index(2)

    @property
    def snap_column(self) -> int:
        """Column of k_fs (basis order 4) in θ."""
        return list(self.cs1.basis_orders).index(4)

    @property
    def evaluation_positions(self) -> Array:
        """Where every GP feedforward is scored, shape (n,), m (CS1's: 501, or 51 with ``quick``)."""
        return self.cs1.evaluation_positions

    @property
    def candidates(self) -> Array:
        """Candidates of the max-variance and MI designs, shape (n̄,), m (CS1's P̄: 501)."""
        return self.cs1.candidates

    def grid(self, kernel: str) -> Array:
        """The equidistant design of ``cs1.n_positions`` positions for ``kernel``, shape (n,), m.

        ``"symmetric"``: CS1's P^G (−240, −160, −80, 0 mm; one half of the beam, the other half is its
        mirror under the symmetric kernel). ``"plain"``: a kernel without the symmetry must see both
        halves, so the same number of points spread from ``cs1.design_start`` to its mirror
        (−240, −80, 80, 240 mm).
        """
        if kernel not in KERNEL_KINDS:
            raise ValueError(f"kernel must be one of {KERNEL_KINDS}, got {kernel!r}")
        if kernel == "symmetric":
            return np.asarray(self.cs1.grid, dtype=float)
        start = float(self.cs1.design_start)
        return np.round(equidistant_design(start, -start, int(self.cs1.n_positions)), 9)

    def quick(self, runs: int = QUICK_RUNS) -> DesignStudyConfig:
        """The same study with ``runs`` runs, evaluated every 10 mm (tests, previews)."""
        return replace(self, cs1=self.cs1.quick(), runs=runs)

    def describe(self) -> dict[str, object]:
        """JSON-compatible description (SI units) of every setting."""
        return {
            "runs": self.runs,
            "seed": self.seed,
            "variants": list(self.variants),
            "grids_m": {k: self.grid(k).tolist() for k in KERNEL_KINDS},
            "cs1": self.cs1.describe(),
        }
