"""Fixtures of the export tests (the models themselves: export_models.py)."""

from __future__ import annotations

import pytest
from export_models import SPECS_2D, extra_kernels, fitted
from sklearn.gaussian_process import kernels as skk

from gpff.gp import ParameterModel
from gpff.kernel_registry import DEFAULT_KERNELS


@pytest.fixture(scope="module")
def all_kernel_models() -> dict[str, ParameterModel]:
    """name → fitted two-parameter model: each spec type (both parameters), and the extra kernels."""
    out = {}
    for name, spec in SPECS_2D.items():
        out[name] = fitted([DEFAULT_KERNELS.build(spec), DEFAULT_KERNELS.build(spec)], mean=["constant", "zero"])
    for name, kernel in extra_kernels().items():
        out[name] = fitted([kernel, skk.ConstantKernel(1.0) * skk.RBF(0.2)], mean=[0.5, "constant"])
    return out
