"""Tests of the design study (gpff.cases.study.design): seeds, one run, the designs, the study, the report."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gpff.cases.cs1.config import CS1Config
from gpff.cases.cs1.interpolation import fit_snap_gp as cs1_fit_snap_gp
from gpff.cases.cs1.interpolation import noise_variance as cs1_noise_variance
from gpff.cases.cs1.setup import Setup
from gpff.cases.study.design.choices import VARIANTS
from gpff.cases.study.design.config import DesignStudyConfig
from gpff.cases.study.design.designs import design_positions, fit_snap_gp, stated_noise_variance
from gpff.cases.study.design.report import FIGURES, SECTIONS, write_design_study_report
from gpff.cases.study.design.runs import RunTask, gp_seed, noise_seed, run_one, run_sequence
from gpff.cases.study.design.study import run_design_study
from gpff.design import floored_measurement_cov
from gpff.kernels import ReflectiveSymmetric

#: 11 evaluation positions every 50 mm, symmetric about 0: small and fast, ends at ±250 mm.
SMALL = DesignStudyConfig(cs1=replace(CS1Config(), evaluation_step=0.05), runs=2, seed=3)


@pytest.fixture(scope="module")
def small_study():
    return run_design_study(SMALL, jobs=1)


def _plain(metrics):
    """The metrics without the timings (which differ between any two runs)."""
    return {k: v for k, v in metrics.items() if k not in ("timings_s", "runtime_s")}


# -- seeds


def test_run_sequence_is_seedsequence_spawning():
    root = np.random.SeedSequence(11)
    children = root.spawn(4)
    for r, child in enumerate(children):
        assert np.array_equal(run_sequence(11, r).generate_state(4), child.generate_state(4))


def test_noise_seeds_depend_on_run_and_position_only():
    seeds = {noise_seed(0, r, p) for r in range(3) for p in (-0.24, 0.24, 0.0, -0.16)}
    assert len(seeds) == 12  # mirrored positions and different runs draw differently
    assert noise_seed(0, 1, -0.24) == noise_seed(0, 1, -0.24 + 1e-12)  # keyed by whole micrometres
    assert gp_seed(0, 1) != gp_seed(0, 2) and gp_seed(0, 1) not in seeds


# -- the designs follow CS1's rules


def test_symmetric_kernel_is_cs1s_reflective_kernel_and_noise_rule():
    from gpff.cases.study.design.designs import snap_kernel

    assert isinstance(snap_kernel("symmetric", 1.0, 0.1), ReflectiveSymmetric)
    assert not isinstance(snap_kernel("plain", 1.0, 0.1), ReflectiveSymmetric)
    cs1 = CS1Config()
    values = np.array([-5.8e-5, -6.5e-6, 1.3e-5, 1.6e-5])
    for ilc in (1e-20, 1e-10):
        assert stated_noise_variance("symmetric", values, cs1.candidates, ilc) == cs1_noise_variance(
            "reflective", values, cs1.candidates, ilc
        )
    noise = stated_noise_variance("symmetric", values, cs1.candidates, 1e-20)[0]
    ours = fit_snap_gp(cs1, "symmetric", np.array(cs1.grid), values, noise, cs1.gp_random_state)
    theirs = cs1_fit_snap_gp(cs1, "reflective", np.array(cs1.grid), values, noise)
    assert ours.hyperparameters_ == theirs.hyperparameters_


def test_max_variance_design_against_a_literal_greedy_and_mi_against_cs1():
    cs1 = CS1Config()
    values = np.array([-5.76e-5, -6.47e-6, 1.26e-5, 1.63e-5])  # θ_fs on the grid, as CS1 learns them
    noise = stated_noise_variance("symmetric", values, cs1.candidates, 4e-18)[0]
    model = fit_snap_gp(cs1, "symmetric", np.array(cs1.grid), values, noise, 0)
    got = design_positions("max_variance", model, cs1.candidates, -0.24, 4)
    # literal greedy: the posterior variance of every candidate given noisy data at the picks, by solve
    cand = cs1.candidates
    cov = floored_measurement_cov(model, cand.reshape(-1, 1))
    picks = [int(np.argmin(np.abs(cand + 0.24)))]
    for _ in range(3):
        a = np.array(picks)
        post = np.diag(cov) - np.einsum("ij,ji->i", cov[:, a], np.linalg.solve(cov[np.ix_(a, a)], cov[a, :]))
        post[a] = -np.inf
        best = np.max(post)
        picks.append(int(np.flatnonzero(post >= best * (1 - 1e-8))[0]))
    np.testing.assert_array_equal(got, cand[picks])
    # the MI design of docs/cs1.md (reflective kernel, grid-fitted hyperparameters): [-240, 0, -160, -250] mm
    mi = design_positions("mi", model, cand, -0.24, 4)
    np.testing.assert_allclose(mi, [-0.24, 0.0, -0.16, -0.25], atol=1e-12)


def test_grids():
    config = DesignStudyConfig()
    np.testing.assert_array_equal(config.grid("symmetric"), [-0.24, -0.16, -0.08, 0.0])
    plain = config.grid("plain")
    np.testing.assert_allclose(plain, [-0.24, -0.08, 0.08, 0.24], atol=1e-12)
    np.testing.assert_array_equal(np.sort(-plain), plain)  # mirror symmetric, bit for bit
    with pytest.raises(ValueError, match="kernel"):
        config.grid("folded")


@pytest.mark.parametrize("bad", [{"runs": 0}, {"runs": 10_001}, {"runs": 2.0}, {"seed": -1}, {"seed": True}])
def test_config_rejects_bad_values(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        DesignStudyConfig(**bad)


# -- one run


def test_a_run_is_reproducible_and_shares_noise_at_shared_positions():
    a, b = run_one(RunTask(SMALL, 1)), run_one(RunTask(SMALL, 1))
    assert np.array_equal(a.snap, b.snap) and a.acceleration == b.acceleration
    # independent of the number of runs
    c = run_one(RunTask(replace(SMALL, runs=5), 1))
    assert np.array_equal(a.snap, c.snap)
    other = run_one(RunTask(SMALL, 0))
    assert not np.array_equal(a.snap, other.snap)
    # the symmetric max-variance and MI designs learn at the same positions here: same draws, same GP
    i, j = VARIANTS.index("max_variance_symmetric"), VARIANTS.index("mi_symmetric")
    np.testing.assert_array_equal(a.positions[i], a.positions[j])
    np.testing.assert_array_equal(a.snap[i], a.snap[j])


def test_symmetric_kernel_predictions_are_mirror_symmetric():
    run = run_one(RunTask(SMALL, 0))
    x = SMALL.evaluation_positions
    np.testing.assert_array_equal(x, -x[::-1])
    for v, name in enumerate(VARIANTS):
        if name.endswith("_symmetric"):
            scale = np.max(np.abs(run.snap[v]))
            np.testing.assert_allclose(run.snap[v], run.snap[v][::-1], rtol=0, atol=1e-12 * scale)


def test_without_noise_the_plain_grid_gp_is_mirror_symmetric_too():
    """The beam is symmetric, so noise-free data on the mirror-symmetric plain grid are symmetric, and so is its GP."""
    quiet = replace(SMALL, cs1=replace(SMALL.cs1, noise_std=0.0))
    run = run_one(RunTask(quiet, 0))
    v = VARIANTS.index("grid_plain")
    scale = np.max(np.abs(run.snap[v]))
    np.testing.assert_allclose(run.snap[v], run.snap[v][::-1], rtol=0, atol=1e-9 * scale)
    noisy = run_one(RunTask(SMALL, 0))
    assert np.max(np.abs(noisy.snap[v] - noisy.snap[v][::-1])) > 1e-9 * scale  # the check above can fail


# -- the study


def test_errors_are_the_loop_errors_of_the_gp_feedforward(small_study):
    """Oracle: simulate the true loop at p with feedforward f = Ψθ (not the sweep's S r − J θ)."""
    cs1 = SMALL.cs1
    setup = Setup(cs1)
    run = small_study.runs[1]
    v = VARIANTS.index("mi_symmetric")
    for i in (0, 3):
        p = float(small_study.sweep.positions[i])
        theta = np.zeros(2)
        theta[SMALL.acceleration_column] = run.acceleration
        theta[SMALL.snap_column] = run.snap[v][i]
        loop = setup.loop(p)
        e = loop.sensitivity(setup.reference) - loop.process_sensitivity(setup.psi @ theta)
        assert small_study.errors[1, v, i] == pytest.approx(np.linalg.norm(e), rel=1e-9)


def test_summaries_are_those_of_the_error_curves(small_study):
    m = small_study.metrics
    for v, name in enumerate(VARIANTS):
        e = small_study.errors[:, v, :]
        got = m["variant"][name]
        assert got["worst_case_error_m"]["runs"] == np.max(e, axis=1).tolist()
        assert got["end_error_m"]["runs"] == np.maximum(e[:, 0], e[:, -1]).tolist()
        assert got["minus_end_error_m"] == e[:, 0].tolist() and got["plus_end_error_m"] == e[:, -1].tolist()
        assert got["worst_case_error_m"]["summary"]["median"] == float(np.median(np.max(e, axis=1)))
    assert m["positions_m"][0] == -0.25 and m["positions_m"][-1] == 0.25
    assert m["winner"]["worst_case_error_m"]["variant"] in VARIANTS
    assert ["max_variance_symmetric", "mi_symmetric"] in m["findings"]["identical_designs"]


def test_results_do_not_depend_on_jobs(small_study):
    two = run_design_study(SMALL, jobs=2)
    assert np.array_equal(two.errors, small_study.errors)
    assert _plain(two.metrics) == _plain(small_study.metrics)


def test_seed_changes_the_runs(small_study):
    other = run_design_study(replace(SMALL, seed=4, runs=1), jobs=1)
    assert not np.array_equal(other.errors[0], small_study.errors[0])


def test_report_is_written_from_the_metrics(small_study, tmp_path):
    page = write_design_study_report(small_study.metrics, tmp_path)
    text = page.read_text(encoding="utf-8")
    for heading in SECTIONS:
        assert f"<h2>{heading}</h2>" in text
    assert small_study.metrics["winner"]["worst_case_error_m"]["statement"].split(":")[0] in text
    for name in FIGURES:
        assert (tmp_path / "figures" / f"{name}.png").stat().st_size > 1000
        assert (tmp_path / "figures" / f"{name}.svg").is_file()
    assert text.count("data:image/png;base64,") == len(FIGURES)
    with pytest.raises(ValueError, match="design study"):
        write_design_study_report({"claims": {}}, tmp_path)


def test_winner_by_kernel_compares_the_designs_of_one_kernel(small_study):
    m = small_study.metrics
    for kind in ("symmetric", "plain"):
        verdict = m["winner_by_kernel"][kind]["worst_case_error_m"]
        members = [verdict["variant"], *verdict["versus"]]
        assert sorted(members) == sorted(v for v in VARIANTS if v.endswith(f"_{kind}"))
        medians = {v: m["variant"][v]["worst_case_error_m"]["summary"]["median"] for v in members}
        assert medians[verdict["variant"]] == min(medians.values())
