"""Multi-axis campaign files: per-axis [reference] bounds, [basis] terms, the per-axis mass model, and refusals."""

from __future__ import annotations

import pytest

from gpff.basis import NAMED_FUNCTIONS
from gpff.campaign.config import ConfigError, parse_config
from gpff.campaign.factory import build_basis, build_model_loop

TWO_AXES = """
[campaign]
seed = 1
[machine]
kind = "file-exchange"
[reference]
kind = "fourth_order"
distance = [0.5e-3, 0.3e-3]
vmax = 1e-3
amax = [1e-2, 2e-2]
jmax = 0.25
smax = 20.0
ts = 1e-3
[basis]
terms = [
  { axis = 0, order = 2 },
  { axis = 0, order = 1 },
  { axis = 1, order = 2 },
  { axis = 1, order = 1 },
  { axis = 1, order = 1, function = "sign" },
]
[model]
kind = "mass"
mass = [2.0, 1.0]
bandwidth_hz = 10.0
[ilc]
trials = 2
[domain]
lower = [-0.2, -0.2]
upper = [0.2, 0.2]
step = [0.1, 0.1]
[gp]
noise_variance = 1e-6
kernels = { type = "rbf", length_scale = [0.3, 0.3], variance = 1.0 }
[design]
strategy = "sequential_mi"
initial = [[0.0, 0.0]]
[stop]
n_positions = 3
"""


def _sub(old: str, new: str, text: str = TWO_AXES) -> str:
    assert old in text, old
    return text.replace(old, new)


def _refused(text: str, *words: str) -> str:
    with pytest.raises(ConfigError) as info:
        parse_config(text)
    msg = str(info.value)
    for word in words:
        assert word in msg, f"{word!r} not in {msg!r}"
    return msg


def test_two_axis_file_parses_with_per_axis_values_and_default_names():
    cfg = parse_config(TWO_AXES)
    ref = cfg.reference
    assert ref.n_axes == 2 and ref.axis_names == ("x", "y")
    assert ref.per_axis("distance") == (0.5e-3, 0.3e-3) and ref.per_axis("vmax") == (1e-3, 1e-3)
    assert ref.longest_distance == 0.5e-3
    assert cfg.basis.n_parameters == 5 and cfg.basis.derivatives is None
    basis = build_basis(cfg)
    assert basis.axes == 2
    assert [(t.axis, t.order, t.function, t.source) for t in basis.terms] == [
        (0, 2, "identity", 0),
        (0, 1, "identity", 0),
        (1, 2, "identity", 1),
        (1, 1, "identity", 1),
        (1, 1, "sign", 1),
    ]
    # the TOML record parses back to the same configuration, lists kept as lists
    again = parse_config(cfg.to_toml())
    assert again == cfg and again.reference.per_axis("amax") == (1e-2, 2e-2)
    tables = cfg.to_dict()
    assert tables["reference"]["distance"] == [0.5e-3, 0.3e-3] and tables["reference"]["vmax"] == 1e-3
    assert tables["basis"]["terms"][4] == {"axis": 1, "order": 1, "function": "sign"}


def test_axis_names_and_a_shared_number_for_every_axis():
    cfg = parse_config(_sub('kind = "fourth_order"\n', 'kind = "fourth_order"\naxes = ["u", "v"]\n'))
    assert cfg.reference.axis_names == ("u", "v")
    three = _sub("distance = [0.5e-3, 0.3e-3]", "distance = 0.5e-3", TWO_AXES)
    three = _sub("amax = [1e-2, 2e-2]", "amax = 1e-2", three)
    three = _sub('kind = "fourth_order"\n', 'kind = "fourth_order"\naxes = ["x", "y", "z"]\n', three)
    three = _sub("mass = [2.0, 1.0]", "mass = 1.0", three)
    cfg = parse_config(three)
    assert cfg.reference.n_axes == 3 and cfg.reference.per_axis("distance") == (0.5e-3,) * 3
    loop = build_model_loop(cfg.model, cfg.reference.ts, cfg.reference.n_axes)
    assert loop.n_axes == 3  # one shared mass and bandwidth on every axis


def test_single_axis_file_reads_and_writes_numbers_as_before():
    single = parse_config(
        TWO_AXES.replace("distance = [0.5e-3, 0.3e-3]", "distance = 0.5e-3")
        .replace("amax = [1e-2, 2e-2]", "amax = 1e-2")
        .replace(TWO_AXES[TWO_AXES.index("terms = [") : TWO_AXES.index("[model]")], "derivatives = [2, 4]\n")
        .replace("mass = [2.0, 1.0]", "mass = 1.0")
        .replace("[0.3, 0.3]", "0.3")
        .replace("[-0.2, -0.2]", "[-0.2]")
        .replace("[0.2, 0.2]", "[0.2]")
        .replace("[0.1, 0.1]", "[0.1]")
        .replace("[[0.0, 0.0]]", "[[0.0]]")
    )
    ref = single.reference
    assert ref.n_axes == 1 and ref.distance == 0.5e-3 and isinstance(ref.distance, float)
    text = single.to_toml()
    assert "distance = 0.0005\n" in text and "axes" not in text and "terms" not in text
    assert single.to_dict()["basis"] == {"derivatives": [2, 4], "time_shift": "none"}
    assert build_basis(single).axes == 1


@pytest.mark.parametrize(
    ("old", "new", "words"),
    [
        # list lengths differ
        (
            "amax = [1e-2, 2e-2]",
            "amax = [1e-2, 2e-2, 3e-2]",
            ("reference.amax", "has 3 values", "reference.distance has 2"),
        ),
        (
            'kind = "fourth_order"\n',
            'kind = "fourth_order"\naxes = ["x", "y", "z"]\n',
            ("reference.distance has 2", "reference.axes names 3"),
        ),
        ("mass = [2.0, 1.0]", "mass = [2.0, 1.0, 3.0]", ("model.mass", "has 3 values", "2 axes")),
        # the move of one axis is too short for ts: the message names that axis
        ("distance = [0.5e-3, 0.3e-3]", "distance = [0.5e-3, 0.3e-6]", ("reference.distance[1] / reference.vmax",)),
        # axis names
        ('kind = "fourth_order"\n', 'kind = "fourth_order"\naxes = ["x", "x"]\n', ("reference.axes", "more than once")),
        ('kind = "fourth_order"\n', 'kind = "fourth_order"\naxes = ["x", "y1"]\n', ("reference.axes[1]", "letters")),
        # an element of a per-axis list is checked like the number
        ("vmax = 1e-3", "vmax = [1e-3, -1.0]", ("reference.vmax[1]", "> 0")),
        ("distance = [0.5e-3, 0.3e-3]", "distance = [0.5e-3, 1e-12]", ("reference.distance[1]", ">= 1e-09 m")),
        ("vmax = 1e-3", "vmax = []", ("reference.vmax", "non-empty")),
        # terms
        ("{ axis = 1, order = 1 },", "{ axis = 2, order = 1 },", ("basis.terms[3].axis", "= 2", "2 (axes 0..1")),
        ("{ axis = 1, order = 1 },", "{ axis = 1, order = 1, source_axis = 5 },", ("basis.terms[3].source_axis",)),
        ('function = "sign"', 'function = "tanh"', ("basis.terms[4].function", *map(repr, NAMED_FUNCTIONS))),
        ('function = "sign"', "function = \"__import__('os')\"", ("basis.terms[4].function",)),
        ("{ axis = 0, order = 2 },", "{ axis = 0, order = 5 },", ("basis.terms[0].order", "above the order", "0..4")),
        ("{ axis = 0, order = 2 },", "{ axis = 0, order = 2, gain = 1 },", ("basis.terms[0]", "unknown key gain")),
        ("{ axis = 0, order = 2 },", "{ axis = 0 },", ("basis.terms[0].order",)),
        ("[basis]\n", "[basis]\nderivatives = [2, 4]\n", ("[basis]", "exactly one of derivatives", "remove one")),
        ("terms = [", "other = [", ("[basis]",)),
    ],
)
def test_refused(old, new, words):
    _refused(_sub(old, new), *words)


def test_neither_derivatives_nor_terms_is_refused():
    start, end = TWO_AXES.index("terms = ["), TWO_AXES.index("[model]")
    _refused(TWO_AXES[:start] + TWO_AXES[end:], "[basis]", "exactly one of derivatives")


def test_derivatives_on_a_multi_axis_reference_are_refused_naming_terms():
    start, end = TWO_AXES.index("terms = ["), TWO_AXES.index("[model]")
    text = TWO_AXES[:start] + "derivatives = [2]\n" + TWO_AXES[end:]
    _refused(text, "basis.derivatives", "single-axis", "2 axes", "basis.terms")


def test_order_above_a_fifth_order_profile():
    text = _sub('kind = "fourth_order"', 'kind = "fifth_order"\ncmax = [1e3, 2e3]')
    assert parse_config(text).reference.per_axis("cmax") == (1e3, 2e3)
    _refused(_sub("{ axis = 0, order = 2 },", "{ axis = 0, order = 6 },", text), "basis.terms[0].order", "<= 5")
    _refused(_sub("cmax = [1e3, 2e3]", "cmax = [1e3, 2e3, 3e3]", text), "reference.cmax", "has 3 values")


def test_the_beam_moves_one_axis_only():
    text = _sub('kind = "file-exchange"', 'kind = "beam"')
    _refused(text, "beam", "reference has 2")


def test_a_bandwidth_of_one_axis_above_the_sampling_limit_names_its_index():
    _refused(_sub("bandwidth_hz = 10.0", "bandwidth_hz = [10.0, 500.0]"), "model.bandwidth_hz[1]", "500 Hz")
