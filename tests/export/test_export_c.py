"""The C export compiles warning-free as strict C99 and agrees with Python at 1,000 random positions to 1e-10
relative: θ_l(p), its posterior variance and one feedforward sample; outside the domain it clamps and flags.

Compiled with the system C compiler (gcc) and ``-std=c99 -Wall -Wextra -Werror -pedantic``; a small driver
generated here reads positions and reference derivatives from stdin and prints what the C functions return.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from export_models import DOMAIN_2D, SPECS_2D, extra_kernels, feedforward_2d

from gpff.basis import derivative
from gpff.export import ExportError, build_document, c_sources, load_json, write_c, write_json
from gpff.trajectory import fourth_order

GCC = shutil.which("gcc") or "gcc"  # the system C compiler; a missing one fails the test (no skip)
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]

DRIVER = r"""
#include <stdio.h>
#include "model.h"

/* reads per line: d coordinates, then n_axes * (max_order + 1) derivatives; prints
 * flags_theta flags_ff bad_index theta[0..] variance[0..] f[0..] (%.17g) */
int main(void)
{
    double p[GPFF_DIM], theta[GPFF_N_PARAMETERS], variance[GPFF_N_PARAMETERS], one, one_var;
    double der[GPFF_N_AXES * (GPFF_MAX_ORDER + 1)], f[GPFF_N_AXES];
    int i;
    unsigned flags, ff_flags, bad;
    for (;;) {
        for (i = 0; i < GPFF_DIM; ++i) {
            if (scanf("%lf", &p[i]) != 1) {
                return 0;
            }
        }
        for (i = 0; i < GPFF_N_AXES * (GPFF_MAX_ORDER + 1); ++i) {
            if (scanf("%lf", &der[i]) != 1) {
                return 1;
            }
        }
        flags = gpff_theta(p, theta, variance);
        ff_flags = gpff_feedforward(p, der, f);
        bad = gpff_parameter(GPFF_N_PARAMETERS, p, &one, &one_var);
        for (i = 0; i < GPFF_N_PARAMETERS; ++i) {  /* the one-parameter entry point agrees exactly */
            gpff_parameter(i, p, &one, &one_var);
            if (one != theta[i] || one_var != variance[i]) {
                return 2;
            }
        }
        printf("%u %u %u", flags, ff_flags, bad);
        for (i = 0; i < GPFF_N_PARAMETERS; ++i) printf(" %.17g", theta[i]);
        for (i = 0; i < GPFF_N_PARAMETERS; ++i) printf(" %.17g", variance[i]);
        for (i = 0; i < GPFF_N_AXES; ++i) printf(" %.17g", f[i]);
        printf("\n");
    }
}
"""


def _build(tmp_path: Path, ff) -> Path:
    h, c = write_c(ff, tmp_path / "model")
    assert (h.name, c.name) == ("model.h", "model.c")
    (tmp_path / "driver.c").write_text(DRIVER, encoding="utf-8")
    exe = tmp_path / "driver"
    proc = subprocess.run(
        [GCC, *STRICT, "-O2", "-o", str(exe), str(c), str(tmp_path / "driver.c"), "-lm"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0 and not proc.stderr, proc.stderr
    return exe


def _run(exe: Path, positions: np.ndarray, derivs: np.ndarray) -> np.ndarray:
    lines = "\n".join(" ".join(repr(float(v)) for v in (*p, *d)) for p, d in zip(positions, derivs))
    proc = subprocess.run([str(exe)], input=lines + "\n", capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return np.array([[float(x) for x in line.split()] for line in proc.stdout.splitlines()])


def _random_inputs(n: int, seed: int, max_order: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = np.array(DOMAIN_2D).T
    P = lo + (hi - lo) * rng.uniform(size=(n, 2))
    D = rng.standard_normal((n, 2 * (max_order + 1)))
    return P, D


@pytest.mark.parametrize("name", [*SPECS_2D, *extra_kernels()])
def test_c_matches_python_at_1000_positions(tmp_path, all_kernel_models, name):
    model = all_kernel_models[name]
    ff = feedforward_2d(model)
    exe = _build(tmp_path, ff)
    exported = load_json(write_json(ff, tmp_path / "model.json"))
    P, D = _random_inputs(1000, seed=3, max_order=exported.max_order)
    out = _run(exe, P, D)
    assert out.shape == (1000, 3 + 2 + 2 + 2)
    assert np.all(out[:, :2] == 0) and np.all(out[:, 2] == 0x4000)  # inside: no flags; bad index flagged
    mean, std = model.predict(P, return_std=True)
    # relative; where θ_l crosses zero, with a floor of 1e-11 of its largest |θ_l| (the terms k·α summed are
    # far larger than such a value, and libm's exp/sin may differ from NumPy's in the last bit)
    np.testing.assert_allclose(out[:, 3:5], mean, rtol=1e-10, atol=1e-11 * float(np.max(np.abs(mean))))
    np.testing.assert_allclose(out[:, 5:7], std**2, rtol=1e-10, atol=1e-10 * float(np.max(std**2)))
    f = np.array([exported.feedforward_sample(p, d) for p, d in zip(P[:50], D[:50])])
    np.testing.assert_allclose(out[:50, 7:9], f, rtol=1e-10, atol=1e-14)


def test_feedforward_sample_is_the_signal_of_a_task(tmp_path, all_kernel_models):
    """C fed with a task's derivatives, sample by sample, gives gpff's frozen feedforward signal."""
    ff = feedforward_2d(all_kernel_models["reflective"])
    exe = _build(tmp_path, ff)
    ref = [fourth_order(0.02, 0.1, 2.0, 100.0, 1e4, 1e-3), fourth_order(-0.01, 0.1, 2.0, 100.0, 1e4, 1e-3)]
    n = max(len(r.time) for r in ref)
    ref = [r.with_settle((n - len(r.time)) * 1e-3) for r in ref]
    at = np.array([0.1, 0.05])
    expected = ff.signal(ref, [0.0, 0.0], at=at)  # (N, 2)
    D = np.zeros((n, 2, 3))
    for a in range(2):
        for k in range(3):
            D[:, a, k] = derivative(ref, k, axis=a)
    out = _run(exe, np.repeat(at[None, :], n, axis=0), D.reshape(n, -1))
    np.testing.assert_allclose(out[:, 7:9], expected, rtol=1e-10, atol=1e-12 * np.max(np.abs(expected)))


def test_outside_the_domain_is_clamped_and_flagged(tmp_path, all_kernel_models):
    ff = feedforward_2d(all_kernel_models["rbf_ard"])
    exe = _build(tmp_path, ff)
    P = np.array([[0.3, 0.0], [-0.3, 0.5], [0.0, -1.0], [np.nan, 0.0], [np.inf, 0.0], [0.1, 0.2]])
    out = _run(exe, P, np.zeros((len(P), 2 * 3)))
    assert [int(x) for x in out[:, 0]] == [0b01, 0b11, 0b10, 0b01 | 0x8000, 0b01, 0]
    assert np.array_equal(out[:, 0], out[:, 1])
    clamped = np.array([[0.25, 0.0], [-0.25, 0.3], [0.0, -0.1], [0.0, 0.0], [0.25, 0.0], [0.1, 0.2]])
    np.testing.assert_allclose(out[:, 3:5], ff.model.predict(clamped), rtol=1e-10)


def test_banner_names_campaign_and_hash(all_kernel_models):
    doc = build_document(feedforward_2d(all_kernel_models["folded"]))
    header, source = c_sources(doc, "stage_ff")
    for text in (header, source):
        assert text.startswith("/* Generated by gpff")
        assert doc["content_sha256"] in text and doc["campaign_id"] in text
    assert "malloc" not in source and "#include <math.h>" in source
    assert "unsigned stage_ff_theta(" in header and "#define STAGE_FF_DIM 2" in header
    with pytest.raises(ExportError, match="prefix must be a C identifier"):
        c_sources(doc, "9lives")
