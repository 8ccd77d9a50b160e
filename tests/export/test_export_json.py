"""The JSON export: its loader reproduces ParameterModel.predict to 1e-12 relative for every kernel, and refuses
other schema versions, a wrong content hash and kernels without an exported form (naming them)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from export_models import DOMAIN_2D, SPECS_2D, data_2d, extra_kernels, feedforward_2d, fitted
from sklearn.gaussian_process import kernels as skk

from gpff.export import (
    SCHEMA_VERSION,
    ExportError,
    build_document,
    canonical_bytes,
    content_hash,
    load_json,
    write_json,
)
from gpff.trajectory import fourth_order


def _queries(n: int = 1000, seed: int = 1) -> np.ndarray:
    lo, hi = np.array(DOMAIN_2D).T
    return lo + (hi - lo) * np.random.default_rng(seed).uniform(size=(n, 2))


@pytest.mark.parametrize("name", [*SPECS_2D, *extra_kernels()])
def test_loader_reproduces_predict(tmp_path, all_kernel_models, name):
    model = all_kernel_models[name]
    path = write_json(feedforward_2d(model), tmp_path / "model.json")
    exported = load_json(path)
    Q = np.vstack([_queries(), data_2d()[0][:5]])  # random positions and training positions
    mean, std = model.predict(Q, return_std=True)
    mean_e, std_e = exported.predict(Q, return_std=True)
    np.testing.assert_allclose(mean_e, mean, rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(std_e, std, rtol=1e-12, atol=1e-12 * float(np.max(std)))
    assert exported.n_parameters_ == 2 and exported.n_features_in_ == 2


def test_document_fields_and_units(tmp_path, all_kernel_models):
    ff = feedforward_2d(all_kernel_models["reflective"])
    doc = build_document(ff)
    assert doc["schema_version"] == SCHEMA_VERSION and doc["campaign_id"] == ff.campaign_id
    assert doc["units"] == {"position": "m", "reference": "m", "time": "s", "force": "N", "k_mfc": "1"}
    assert doc["domain"] == {"lower": [-0.25, -0.1], "upper": [0.25, 0.3]}
    assert [t["function"] for t in doc["basis"]["terms"]] == ["identity", "sign"]
    assert [t["unit"] for t in doc["basis"]["terms"]] == ["kg", "N"]
    par = doc["parameters"][0]
    assert par["kernel"]["type"] == "reflective" and par["kernel"]["center"] == [0.02]
    assert sorted(set(par["training_counts"])) == [1, 3]  # repeated estimates aggregated
    # α solves (K_uu + σ² diag(1/m)) α = ȳ − μ, with K from the exported Cholesky factor
    L = np.array(par["cholesky"])
    resid = L @ L.T @ np.array(par["alpha"]) - (np.array(par["training_means"]) - par["prior_mean"])
    assert np.max(np.abs(resid)) < 1e-10 * np.max(np.abs(par["training_means"]))
    assert doc["content_sha256"] == content_hash(doc)
    assert b"content_sha256" not in canonical_bytes(doc)


def test_exported_feedforward_equals_the_original(tmp_path, all_kernel_models):
    ff = feedforward_2d(all_kernel_models["sum_of_three"])
    loaded = load_json(write_json(ff, tmp_path / "m.json")).feedforward()
    ref = [fourth_order(0.01, 0.1, 2.0, 100.0, 1e4, 1e-3), fourth_order(0.02, 0.1, 2.0, 100.0, 1e4, 1e-3)]
    n = max(len(r.time) for r in ref)
    ref = [r.with_settle((n - len(r.time)) * 1e-3) for r in ref]
    for at in ("start", "middle", "end"):
        np.testing.assert_allclose(loaded.signal(ref, [0.0, 0.1], at=at), ff.signal(ref, [0.0, 0.1], at=at), rtol=1e-12)
    np.testing.assert_allclose(
        loaded.along_trajectory(ref, [0.0, 0.1]), ff.along_trajectory(ref, [0.0, 0.1]), rtol=1e-12, atol=1e-15
    )


@pytest.mark.parametrize("name", ["reflective", "sum_of_three"])
def test_loader_gives_the_joint_covariance_and_draws_along_the_trajectory(tmp_path, all_kernel_models, name):
    """predict(return_cov=True) as the model's, and so the feedforward's uncertainty along a move: its
    covariance F Fᵀ (the envelope's input) and its draws' mean and spread."""
    model = all_kernel_models[name]
    ff = feedforward_2d(model)
    loaded = load_json(write_json(ff, tmp_path / "m.json"))
    Q = _queries(60)
    mean, std, cov = model.predict(Q, return_std=True, return_cov=True)
    mean_e, std_e, cov_e = loaded.predict(Q, return_std=True, return_cov=True)
    np.testing.assert_allclose(mean_e, mean, rtol=1e-12)
    np.testing.assert_allclose(std_e, std, rtol=1e-12, atol=1e-12 * float(np.max(std)))
    np.testing.assert_allclose(cov_e, cov, rtol=0, atol=1e-12 * float(np.max(np.abs(cov))))
    _, cov_only = loaded.predict(Q, return_cov=True)
    np.testing.assert_array_equal(cov_only, cov_e)
    ref = [fourth_order(0.2, 0.1, 2.0, 100.0, 1e4, 1e-3), fourth_order(0.1, 0.1, 2.0, 100.0, 1e4, 1e-3)]
    n = max(len(r.time) for r in ref)
    ref = [r.with_settle((n - len(r.time)) * 1e-3) for r in ref]
    start = [-0.1, 0.0]
    F = ff.covariance_factor(ref, start, at="along")
    F_e = loaded.feedforward().covariance_factor(ref, start, at="along")
    for a in range(2):  # the factors may differ by a rotation: compare the covariances they give
        C, C_e = F[:, a, :] @ F[:, a, :].T, F_e[:, a, :] @ F_e[:, a, :].T
        np.testing.assert_allclose(C_e, C, rtol=0, atol=1e-9 * float(np.max(np.abs(C))))
    draws = loaded.feedforward().samples(ref, start, 400, rng=5, at="along")
    centre = ff.along_trajectory(ref, start)
    assert draws.shape == (400, *centre.shape)
    spread = np.sqrt(np.einsum("nam,nam->na", F, F))  # exact pointwise std of f
    z = (draws.mean(axis=0) - centre) / np.where(spread > 0, spread / np.sqrt(400), 1.0)
    assert np.max(np.abs(z)) < 5.0  # the draws' mean is the posterior mean, within sampling error


def test_a_joint_covariance_of_too_many_positions_is_refused(tmp_path, all_kernel_models):
    loaded = load_json(write_json(feedforward_2d(all_kernel_models["reflective"]), tmp_path / "m.json"))
    with pytest.raises(ValueError, match="at most 4096 positions"):
        loaded.predict(_queries(5000), return_cov=True)


def test_reindented_file_still_loads(tmp_path, all_kernel_models):
    path = write_json(feedforward_2d(all_kernel_models["rbf_ard"]), tmp_path / "m.json")
    doc = json.loads(path.read_text(encoding="utf-8"))
    path.write_text(json.dumps(doc, indent=4, sort_keys=False), encoding="utf-8")  # layout is not content
    assert load_json(path).content_sha256 == doc["content_sha256"]


def test_wrong_hash_is_refused(tmp_path, all_kernel_models):
    path = write_json(feedforward_2d(all_kernel_models["rbf_ard"]), tmp_path / "m.json")
    doc = json.loads(path.read_text(encoding="utf-8"))
    doc["parameters"][0]["alpha"][0] *= 1.0 + 1e-12  # one weight changed in its 13th digit
    path.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(ExportError, match="content hash mismatch.*export the model again"):
        load_json(path)


def test_other_schema_version_is_refused(tmp_path, all_kernel_models):
    path = write_json(feedforward_2d(all_kernel_models["rbf_ard"]), tmp_path / "m.json")
    doc = json.loads(path.read_text(encoding="utf-8"))
    doc["schema_version"] = SCHEMA_VERSION + 1
    doc["content_sha256"] = content_hash(doc)  # a consistent file of another version
    path.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(
        ExportError, match=f"schema_version {SCHEMA_VERSION + 1}.*reads schema_version {SCHEMA_VERSION}"
    ):
        load_json(path)


def test_not_an_export_and_malformed_fields_are_refused(tmp_path, all_kernel_models):
    path = tmp_path / "m.json"
    path.write_text('{"format": "gpff.ParameterModel"}', encoding="utf-8")
    with pytest.raises(ExportError, match="not a gpff feedforward export"):
        load_json(path)
    path.write_text("{not json", encoding="utf-8")
    with pytest.raises(ExportError, match="not a JSON document"):
        load_json(path)
    doc = build_document(feedforward_2d(all_kernel_models["rbf_ard"]))
    doc["parameters"][1]["kernel"] = {"type": "bessel", "order": 3}
    doc["content_sha256"] = content_hash(doc)
    path.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(ExportError, match=r"parameters\[1\]\.kernel: unknown kernel node type 'bessel'"):
        load_json(path)
    doc = build_document(feedforward_2d(all_kernel_models["rbf_ard"]))
    del doc["parameters"][0]["cholesky"]
    doc["content_sha256"] = content_hash(doc)
    path.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(ExportError, match="required field is missing"):
        load_json(path)


class _MyKernel(skk.RBF):
    """A user's kernel (a subclass: its evaluation may differ, so it has no exported form)."""


@pytest.mark.parametrize(
    ("kernel", "named"),
    [(_MyKernel(0.2), "_MyKernel"), (skk.Matern(0.2, nu=3.5), "Matern with nu = 3.5")],
)
def test_kernels_without_an_exported_form_are_refused_by_name(kernel, named):
    model = fitted([skk.RBF(0.2), kernel])
    with pytest.raises(ExportError, match=f"parameter 1 .*{named}"):
        build_document(feedforward_2d(model))


def test_callable_kmfc_and_missing_domain_are_refused(all_kernel_models):
    from gpff.feedforward import PositionDependentFeedforward

    ff = feedforward_2d(all_kernel_models["rbf_ard"])
    with_kmfc = PositionDependentFeedforward(
        ff.model, ff.basis, k_mfc=lambda p: np.ones(p.shape[:-1] + (2,)), domain=DOMAIN_2D
    )
    with pytest.raises(ExportError, match="K_mfc"):
        build_document(with_kmfc)
    with pytest.raises(ExportError, match="no domain"):
        build_document(PositionDependentFeedforward(ff.model, ff.basis))
