"""The names and limits the design study and its command share, importable without the numerical stack."""

from __future__ import annotations

__all__ = [
    "DEFAULT_RUNS",
    "DESIGNS",
    "KERNEL_KINDS",
    "MAX_JOBS",
    "MAX_RUNS",
    "QUICK_RUNS",
    "VARIANTS",
    "variant_label",
]

#: The compared designs: the equidistant grid, greedy maximum posterior variance (entropy) and greedy
#: mutual information (the article's eq. 23–27), in this order (which also breaks exact ties).
DESIGNS = ("grid", "max_variance", "mi")
#: The snap-parameter kernels: "symmetric", CS1's eq. (35) as printed (gpff.kernels.ReflectiveSymmetric
#: about p = 0 on C·RBF), and "plain", the same C·RBF without the symmetry.
KERNEL_KINDS = ("symmetric", "plain")
#: Every design with every kernel: ``<design>_<kernel>``.
VARIANTS = tuple(f"{d}_{k}" for k in KERNEL_KINDS for d in DESIGNS)
#: Runs of ``gpff study design`` without ``--runs`` (about 80 s of one core here; docs/design-study.md, 'Runtime').
DEFAULT_RUNS = 100
#: Runs of ``--quick`` without ``--runs``.
QUICK_RUNS = 3
#: At most this many runs (each keeps its error curves in memory: about 24 kB per run).
MAX_RUNS = 10_000
#: At most this many local worker processes.
MAX_JOBS = 256

_DESIGN_LABELS = {"grid": "grid", "max_variance": "max. variance", "mi": "MI"}
_KERNEL_LABELS = {"symmetric": "symmetric kernel", "plain": "plain kernel"}


def variant_label(variant: str) -> str:
    """Words for a variant name, e.g. ``"mi_symmetric"`` → ``"MI, symmetric kernel"``."""
    design, _, kernel = variant.rpartition("_")
    if design not in _DESIGN_LABELS or kernel not in _KERNEL_LABELS:
        raise ValueError(f"unknown variant {variant!r}; the variants are {VARIANTS}")
    return f"{_DESIGN_LABELS[design]}, {_KERNEL_LABELS[kernel]}"
