"""A reduced CS2 run: the metrics' keys and shapes, the claims, the report, and independence of --jobs."""

from __future__ import annotations

import json

import numpy as np

from gpff.cases.cs2 import DESIGNS, METHODS
from gpff.cases.cs2.evaluation import evaluate_positions
from gpff.cases.cs2.report import FIGURES, write_cs2_report


def test_metrics_hold_the_documented_keys_and_shapes(small_result, small_config):
    m = small_result.metrics
    n, k = small_config.n_positions, len(small_config.test_positions)
    assert np.shape(m["training_positions"]) == (n, 2)
    assert set(m["training_positions_by_design"]) == set(DESIGNS)
    np.testing.assert_array_equal(
        m["training_positions"], m["training_positions_by_design"][small_config.default_design]
    )
    assert np.shape(m["test_positions"]) == (k, 2)
    for key in ("error_2norm", "error_2norm_noise_free", "error_peak", "error_peak_noise_free"):
        assert set(m[key]) == set(METHODS)
        for method in METHODS:
            assert {a: len(v) for a, v in m[key][method].items()} == {"x": k, "y": k}
    kv = m["kmfc_validation"]
    for key in ("x", "kmfc_true", "kmfc_calibrated", "gp_acceleration_x_mean", "gp_acceleration_x_std"):
        assert len(kv[key]) == small_config.calibration_segments
    ilc = m["ilc_center"]
    assert len(ilc["error_2norm"]["x"]) == len(ilc["error_2norm"]["y"]) == small_config.n_trials
    assert np.shape(ilc["theta"]) == (small_config.n_trials, 5) and len(ilc["theta_names"]) == 5
    assert m["seed"] == 0 and m["runtime_s"] > 0 and isinstance(m["gpff_version"], str)
    assert set(m["timings_s"]) >= {"learning", "evaluation", "validation"}
    assert set(m["claims"]["verdicts"]) >= {
        "ilc_center_converges",
        "gp_within_local_ilcbf",
        "default_design_is_the_better",
    }
    json.dumps(m, allow_nan=False)


def test_the_study_is_consistent(small_result, small_config):
    m, t = small_result.metrics, small_result.trainings
    n, trials = small_config.n_positions, small_config.n_trials
    first, last = small_config.data_trials
    for training in t.values():  # the shapes learn() documents (the campaign engine must give the same)
        assert training.estimates.shape == (n, last - first + 1, 5)
        assert training.theta.shape == (n, trials + 1, 5) and training.error_2norm.shape == (n, trials, 2)
        assert training.gains.shape == (n - 1,) and training.deltas.shape == (n - 1, small_config.grid_points**2)
        assert len(training.decision_hyperparameters) == n - 1 and len(training.hyperparameters) == 5
        np.testing.assert_array_equal(training.estimates, training.theta[:, first : last + 1])
    # both designs start at the centre with the same seeded trials: the same centre estimate
    np.testing.assert_array_equal(t["joint"].estimates[0], t["y_acceleration"].estimates[0])
    np.testing.assert_allclose(m["theta"]["position_independent"][0], t["joint"].estimates[0].mean(axis=0))
    # measured errors of the same θ with common random numbers: position independent is one θ at every position
    assert np.all(np.asarray(m["error_2norm"]["optimum"]["x"]) > 0)
    # no training position is a test position
    for d in DESIGNS:
        pos = np.asarray(m["training_positions_by_design"][d])
        assert np.min(np.abs(pos[:, None, :] - np.asarray(m["test_positions"])[None]).max(axis=2)) > 1e-6
    # the refined optimum is at least as good as the closed form on the noise-free twin
    path = np.asarray(m["optimum_refinement"])
    assert np.all(path[:, -1] <= path[:, 0])


def test_the_report_is_written_from_the_metrics_alone(small_result, tmp_path):
    metrics = json.loads(json.dumps(small_result.metrics))  # as read back from metrics.json
    page = write_cs2_report(metrics, tmp_path)
    text = page.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>") and "data:image/png;base64," in text
    for name in FIGURES:
        assert (tmp_path / "figures" / f"{name}.png").stat().st_size > 0
        assert (tmp_path / "figures" / f"{name}.svg").stat().st_size > 0
    assert "DESIGN.md" not in text and "issue" not in text.lower()


def test_evaluation_does_not_depend_on_jobs(small_config):
    tests = small_config.test_positions_m[:2]
    given = [{"position_independent": np.array([4.1, 1.0, 1.6, 3.0, -1e-8])} for _ in tests]
    one = evaluate_positions(small_config, tests, given, jobs=1)
    two = evaluate_positions(small_config, tests, given, jobs=2)
    for a, b in zip(one, two):
        for name in a.theta:
            np.testing.assert_array_equal(a.theta[name], b.theta[name])
            np.testing.assert_array_equal(a.measured_trials_2norm[name], b.measured_trials_2norm[name])
