"""Exact per-position statistics under any sequence of appends and withdrawals, against a recount.

The oracle is independent of the integer scaling: ``fractions.Fraction`` sums of the remaining rows,
rounded once, and Python's min/max.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpff.campaign.exact_sums import EXTREMES_KEPT, Accumulator, decode_exact, exact_integers, position_key


@given(st.lists(st.floats(allow_nan=False, allow_infinity=False, width=64), min_size=1, max_size=50))
def test_every_float_is_an_exact_integer_multiple_of_the_smallest_subnormal(values):
    for v, n in zip(values, exact_integers(values)):
        assert Fraction(n, 2**1074) == Fraction(v)


def _recount(rows: dict[int, tuple[bytes, tuple[float, float]]], key: bytes) -> tuple:
    mine = [(i, t) for i, (k, t) in sorted(rows.items()) if k == key]
    values = [[Fraction(t[j]) for _, t in mine] for j in range(2)]
    n = len(mine)
    sums = [sum(v, Fraction(0)) for v in values]
    m2 = [sum(((x - s / n) ** 2 for x in v), Fraction(0)) for v, s in zip(values, sums)]
    lo = [min(t[j] for _, t in mine) for j in range(2)]
    hi = [max(t[j] for _, t in mine) for j in range(2)]
    low = [sorted((t[j], i) for i, t in mine)[:EXTREMES_KEPT] for j in range(2)]
    high = [sorted(((t[j], i) for i, t in mine), key=lambda e: (-e[0], e[1]))[:EXTREMES_KEPT] for j in range(2)]
    return n, [float(s) for s in sums], [float(m) for m in m2], lo, hi, low, high


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), steps=st.integers(1, 12))
def test_any_sequence_of_appends_and_withdrawals_matches_a_recount(seed, steps):
    rng = np.random.default_rng(seed)
    keys = [position_key([p]) for p in (-0.1, 0.0, 0.1)]
    acc, rows, next_id = Accumulator(2), {}, 1
    for _ in range(steps):
        if rows and rng.random() < 0.4:  # withdraw a random subset, often holding extremes
            ids = sorted(rng.choice(sorted(rows), size=int(rng.integers(1, len(rows) + 1)), replace=False).tolist())
            taken = [rows.pop(i) for i in ids]
            again = acc.subtract([k for k, _ in taken], [t for _, t in taken], ids)
            for key in again:
                rest = [(i, t) for i, (k, t) in sorted(rows.items()) if k == key]
                acc.set_extremes(key, [t for _, t in rest], [i for i, _ in rest])
        else:
            n = int(rng.integers(1, 30))
            new_keys = [keys[int(i)] for i in rng.integers(0, 3, n)]
            theta = np.round(rng.normal(0.0, 1.0, (n, 2)), int(rng.integers(1, 4)))  # ties happen
            ids = list(range(next_id, next_id + n))
            next_id += n
            acc.add(new_keys, theta, ids)
            rows.update({i: (k, (float(t[0]), float(t[1]))) for i, k, t in zip(ids, new_keys, theta)})
        table = acc.table()
        assert set(table) == {k for k, _ in rows.values()}
        for key, (count, sums, m2, lo, hi, text) in table.items():
            n, e_sums, e_m2, e_lo, e_hi, e_low, e_high = _recount(rows, key)
            assert count == n and sums.tolist() == e_sums and m2.tolist() == e_m2
            assert lo.tolist() == e_lo and hi.tolist() == e_hi
            _, _, low, high = decode_exact(text, 2)
            for kept, full in ((low, e_low), (high, e_high)):
                assert all(k and k == f[: len(k)] for k, f in zip(kept, full))  # a prefix of the recount's


def test_taking_away_more_than_a_position_holds_is_refused():
    acc = Accumulator(1)
    key = position_key([0.0])
    acc.add([key], [[1.0]], [1])
    with pytest.raises(ValueError, match="more estimates taken away"):
        acc.subtract([key, key], [[1.0], [1.0]], [1, 2])


@pytest.mark.parametrize(
    "text, problem",
    [
        ("{", "not valid JSON"),
        ('{"s": ["1"], "q": ["1"]}', "an object of 's', 'q', 'lo' and 'hi'"),
        ('{"s": ["xyz"], "q": ["1"], "lo": [[[1.0, 1]]], "hi": [[[1.0, 1]]]}', "'s' are not 1 hexadecimal"),
        ('{"s": ["1"], "q": ["-1"], "lo": [[[1.0, 1]]], "hi": [[[1.0, 1]]]}', "negative"),
        ('{"s": ["1"], "q": ["1"], "lo": [[]], "hi": [[[1.0, 1]]]}', "'lo' are not 1 lists"),
        ('{"s": ["1"], "q": ["1"], "lo": [[[1.0, 0]]], "hi": [[[1.0, 1]]]}', "'lo' are not 1 lists"),
        ('{"s": ["1"], "q": ["1"], "lo": [[[1.0, 1]]], "hi": [[["x", 1]]]}', "'hi' are not 1 lists"),
        ('{"s": ["' + "f" * 5000 + '"], "q": ["1"], "lo": [], "hi": []}', "expected size"),
    ],
)
def test_damaged_exact_sums_are_refused_naming_the_problem(text, problem):
    with pytest.raises(ValueError, match=problem):
        decode_exact(text, 1)
