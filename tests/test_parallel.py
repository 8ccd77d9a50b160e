"""gpff.parallel.map_tasks: the same results, in task order, here and in worker processes."""

from __future__ import annotations

import numpy as np
import pytest

from gpff.parallel import map_tasks


def seeded_draw(seed: int) -> np.ndarray:
    """A task whose result depends on its seed alone."""
    return np.random.default_rng(seed).standard_normal(5)


def test_worker_processes_give_the_serial_results_in_task_order() -> None:
    seeds = [7, 3, 11, 0, 5]
    serial = map_tasks(seeded_draw, seeds)
    pooled = map_tasks(seeded_draw, seeds, jobs=2)
    expected = [np.random.default_rng(s).standard_normal(5) for s in seeds]
    for a, b, c in zip(serial, pooled, expected):
        np.testing.assert_array_equal(a, c)
        np.testing.assert_array_equal(b, c)


def test_progress_counts_every_task() -> None:
    seen: list[int] = []
    map_tasks(seeded_draw, [1, 2, 3], jobs=2, progress=seen.append)
    assert seen == [1, 2, 3]


@pytest.mark.parametrize("jobs", [0, -1, 1.5, True, "2"])
def test_jobs_must_be_a_positive_integer(jobs: object) -> None:
    with pytest.raises(ValueError, match="jobs must be a positive integer"):
        map_tasks(seeded_draw, [1], jobs=jobs)  # type: ignore[arg-type]


def fails_on_two(value: int) -> int:
    if value == 2:
        raise ValueError("two is refused")
    return value


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_task_is_reraised_with_a_note_naming_it(jobs: int) -> None:
    with pytest.raises(ValueError, match="two is refused") as info:
        map_tasks(fails_on_two, [1, 2, 3], jobs=jobs)
    notes = getattr(info.value, "__notes__", [])
    assert any("task 1 of 3" in n and "fails_on_two(2)" in n for n in notes), notes
