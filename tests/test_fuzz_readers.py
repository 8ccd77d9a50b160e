"""Fuzz of every reader of user files: malformed or extreme bytes are refused with a message, or accepted.

Each reader gets 150-200 inputs (850 in all, derandomized, so CI runs the same ones every time):
a good file of its format with bytes flipped, cut, repeated or inserted, extreme numbers written into it,
and (for ``.npz``) arrays of hostile shapes and dtypes behind hand-written ``.npy`` headers. The outcome
must be a refusal by a ValueError with a message (SignalFileError, ConfigError, pydantic's
ValidationError are ValueErrors) or acceptance with finite values of the planned shape; any other
exception (TypeError, IndexError, MemoryError, zlib.error, RecursionError, …) fails the test. The same
kinds of input, 2,150 of them, go through the commands themselves in tests/campaign/test_fuzz_commands.py.
"""

from __future__ import annotations

import io
import math
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gpff.campaign.config import parse_config
from gpff.campaign.estimates_io import read_estimates
from gpff.signals_io import Measurement, TrialRequest, read_measurement, write_measurement

N = 16
TS = 1e-3
REQUEST = TrialRequest(
    request_id="abcd1234-s000-t00",
    position=[0.1],
    reference=np.linspace(0.0, 1e-3, N),
    feedforward=np.zeros(N),
    ts=TS,
)
TEMPLATE = Path(__file__).parent / "campaign" / "data" / "small-campaign.toml"
FUZZ = settings(
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

_EXTREME = st.sampled_from(
    ["1e308", "-1e308", "1e309", "5e-324", "-0.0", "nan", "inf", "1e155", "1e-320", "9" * 400, "0x10", "1_0", "١"]
)


@pytest.fixture(scope="module")
def work():
    with tempfile.TemporaryDirectory(prefix="gpff-fuzz-") as d:
        yield Path(d)


def _good(suffix: str) -> bytes:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"m{suffix}"
        error = np.random.default_rng(3).normal(scale=1e-6, size=N)
        write_measurement(path, Measurement(REQUEST.request_id, error, TS))
        return path.read_bytes()


@st.composite
def _mutated(draw: st.DrawFn, good: bytes) -> bytes:
    """``good`` with 1-4 edits: a flipped, deleted, inserted or repeated byte run, or a cut."""
    data = bytearray(good)
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, max(len(data) - 1, 0)))
        edit = draw(st.sampled_from(["flip", "delete", "insert", "repeat", "cut"]))
        if edit == "flip" and data:
            data[at] ^= draw(st.integers(1, 255))
        elif edit == "delete":
            del data[at : at + draw(st.integers(1, 64))]
        elif edit == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=32))
        elif edit == "repeat":
            data[at:at] = data[at : at + draw(st.integers(1, 64))] * draw(st.integers(1, 8))
        else:
            del data[at:]
    return bytes(data)


def _text_with_extremes(draw: st.DrawFn, text: str) -> str:
    """``text`` with some of its numbers replaced by extreme or malformed ones."""
    import re

    numbers = list(re.finditer(r"(?<![\w.])[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?", text))
    if not numbers:
        return text
    for m in sorted(
        draw(st.lists(st.sampled_from(numbers), min_size=1, max_size=3, unique_by=lambda m: m.start())),
        key=lambda m: -m.start(),
    ):
        text = text[: m.start()] + draw(_EXTREME) + text[m.end() :]
    return text


def _check_outcome(read, path: Path) -> None:
    try:
        result = read(path)
    except ValueError as exc:
        assert str(exc).strip(), f"a refusal without a message: {type(exc).__name__}"
        return
    for arr in result:
        assert np.all(np.isfinite(arr)), "accepted values must be finite"


def _measurement(path: Path) -> tuple[np.ndarray, ...]:
    m = read_measurement(path, REQUEST)
    assert m.error.shape == (N,)
    return (m.error,)


# ------------------------------------------------------------------------------------------- .npz


def _npy(descr: str, shape: tuple[int, ...], fortran: bool, payload: bytes) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": fortran, "shape": shape})
    return buf.getvalue() + payload


_HOSTILE_NPY = st.builds(
    _npy,
    st.sampled_from(["<f8", ">f8", "<f4", "<f2", "|b1", "<c16", "<i8", "|O", "<U4", "|V8", "<M8[s]", "<f16"]),
    st.one_of(
        st.just((N,)),
        st.tuples(st.integers(0, 2**62)),
        st.tuples(st.integers(0, 2**31), st.integers(0, 2**31)),
        st.lists(st.integers(0, 4), max_size=6).map(tuple),
    ),
    st.booleans(),
    st.binary(max_size=256),
)


@st.composite
def _hostile_npz(draw: st.DrawFn) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", draw(st.sampled_from([zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED]))) as z:
        z.writestr("request_id.npy", _npy("<U17", (), False, REQUEST.request_id.encode("utf-32-le")))
        z.writestr("ts.npy", _npy("<f8", (), False, np.float64(TS).tobytes()))
        z.writestr("unit.npy", _npy("<U1", (), False, "m".encode("utf-32-le")))
        z.writestr("error.npy", draw(_HOSTILE_NPY))
    return buf.getvalue()


@settings(FUZZ, max_examples=200)
@given(data=st.one_of(_mutated(_good(".npz")), _hostile_npz()))
def test_npz_measurements(data: bytes, work: Path) -> None:
    path = work / "m.npz"
    path.write_bytes(data)
    _check_outcome(_measurement, path)


# ------------------------------------------------------------------------------------------- .mat


@st.composite
def _mat_with_extremes(draw: st.DrawFn) -> bytes:
    fields: dict[str, object] = {"request_id": REQUEST.request_id, "ts": TS, "unit": "m"}
    value = draw(st.sampled_from([1e308, -1e308, 5e-324, np.nan, np.inf, 1e155, 0.0]))
    error = np.full(draw(st.sampled_from([N, N - 1, 0, 1])), value)
    dtype = draw(st.sampled_from([np.float64, np.float32, np.int16, np.bool_, np.complex128]))
    with np.errstate(invalid="ignore", over="ignore"):  # NaN/1e308 cast to int16/float32 on purpose
        fields["error"] = error.astype(dtype)
    if draw(st.booleans()):
        fields = {"S": fields}  # a struct saved without -struct
    buf = io.BytesIO()
    scipy.io.savemat(buf, fields, oned_as=draw(st.sampled_from(["row", "column"])))
    return buf.getvalue()


@settings(FUZZ, max_examples=150)
@given(data=st.one_of(_mutated(_good(".mat")), _mat_with_extremes()))
def test_mat_measurements(data: bytes, work: Path) -> None:
    path = work / "m.mat"
    path.write_bytes(data)
    _check_outcome(_measurement, path)


# ------------------------------------------------------------------------------------------- .csv


@st.composite
def _csv_with_extremes(draw: st.DrawFn, good: bytes) -> bytes:
    return _text_with_extremes(draw, good.decode("utf-8")).encode("utf-8")


@settings(FUZZ, max_examples=150)
@given(data=st.one_of(_mutated(_good(".csv")), _csv_with_extremes(_good(".csv"))))
def test_csv_measurements(data: bytes, work: Path) -> None:
    path = work / "m.csv"
    path.write_bytes(data)
    _check_outcome(_measurement, path)


_ESTIMATES = b"# estimates\np,k_fa,k_fs\n0.01,0.157,1.5e-5\n-0.05,0.158,9e-6\n0.2,0.156,2e-5\n"


@st.composite
def _estimates_npz(draw: st.DrawFn) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("positions.npy", draw(_HOSTILE_NPY))
        z.writestr("estimates.npy", draw(_HOSTILE_NPY))
    return buf.getvalue()


@settings(FUZZ, max_examples=200)
@given(
    data=st.one_of(_mutated(_ESTIMATES), _csv_with_extremes(_ESTIMATES), _estimates_npz()),
    suffix=st.sampled_from([".csv", ".npz"]),
)
def test_estimates(data: bytes, suffix: str, work: Path) -> None:
    path = work / f"e{suffix}"
    path.write_bytes(data)

    def read(p: Path) -> tuple[np.ndarray, ...]:
        positions, estimates = read_estimates(p, 1, 2)
        assert positions.shape[1] == 1 and estimates.shape == (positions.shape[0], 2)
        return positions, estimates

    _check_outcome(read, path)


# ------------------------------------------------------------------------------------------- TOML


@st.composite
def _toml(draw: st.DrawFn) -> str:
    text = TEMPLATE.read_text(encoding="utf-8") + '\n[machine]\nkind = "beam"\nnoise_std = 1e-9\n'
    how = draw(st.sampled_from(["numbers", "bytes", "lines"]))
    if how == "numbers":
        return _text_with_extremes(draw, text)
    if how == "bytes":
        return draw(_mutated(text.encode())).decode("utf-8", "replace")
    lines = text.splitlines()
    i = draw(st.integers(0, len(lines) - 1))
    lines[i] = draw(st.sampled_from(["", "[gp]", "x = 1", "kernels = [[[[1]]]]", "n_restarts = 1e12", lines[i] * 2]))
    return "\n".join(lines) + "\n"


@settings(FUZZ, max_examples=150)
@given(text=_toml())
def test_toml_configurations(text: str) -> None:
    try:
        cfg = parse_config(text)
    except ValueError as exc:
        assert str(exc).strip()
        return
    assert math.isfinite(cfg.reference.distance) and cfg.reference.distance > 0
