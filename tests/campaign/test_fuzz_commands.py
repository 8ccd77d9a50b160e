"""Fuzz of the commands that take user files: ``ingest`` (.npz, .mat, .csv), ``append`` (.csv, .npz), ``init`` (TOML).

Every input goes through the command line (``gpff.cli.main``, in process) against a real campaign
directory. The outcome must be exit status 2 with one line ``gpff: error: …`` and the campaign
directory byte for byte as before (every file of it), or exit status 0, after which the later
commands succeed: ``status`` at once; ``next`` (ingest); ``report`` whenever the campaign is reset
(a finished file-exchange campaign, every 25 appends) and at the end — on the store holding
every accepted input since the last reset, so a value that breaks the report is caught with its
companions. Inputs are derived from a good file of the pending request: bytes flipped, cut,
repeated or inserted, numbers replaced by extreme or malformed ones, hostile ``.npy`` headers,
``.mat`` files of extreme values and dtypes (a struct saved without ``-struct`` too) and deeply
nested TOML. 2,150 inputs in all, derandomized: CI runs the same ones every time.
"""

from __future__ import annotations

import contextlib
import functools
import io
import re
import shutil
import zipfile
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gpff.campaign.store import Store
from gpff.cli import main
from gpff.signals_io import Measurement, read_request, write_measurement

TEMPLATE = Path(__file__).resolve().parent / "data" / "small-campaign.toml"
FUZZ = settings(
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
)
EXTREMES = ["1e308", "-1e308", "1e309", "5e-324", "-0.0", "nan", "inf", "1e155", "1e-320", "9" * 400, "0x10", "1_0"]
EXTREMES += ["١", "1e-250", "1e-90", "3e5", "-7e-12", "", "1,5"]
APPENDS_PER_RESET = 25


def _config(machine: str) -> str:
    table = (
        'kind = "beam"\nnoise_std = 1e-9\n' if machine == "beam" else f'kind = "file-exchange"\nformat = "{machine}"\n'
    )
    return TEMPLATE.read_text(encoding="utf-8") + f"\n[machine]\n{table}"


def gpff(*args: object) -> tuple[int, str, str]:
    """Run the command line in process; (exit status, stdout, stderr). Any exception escaping main fails the test."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in args])
    return rc, out.getvalue(), err.getvalue()


def _files(directory: Path) -> dict[str, bytes]:
    """Every file of a campaign directory, by relative path; SQLite's transient -shm/-wal side files apart.

    After every command the store's whole record must be in ``campaign.sqlite`` itself (no write-ahead
    log with content left behind, so a copy of the store file alone is complete).
    """
    wal = directory / "campaign.sqlite-wal"
    assert not wal.exists() or wal.stat().st_size == 0, "the store's record is left partly in its -wal file"
    return {
        str(p.relative_to(directory)): p.read_bytes()
        for p in sorted(directory.rglob("*"))
        if p.is_file() and not p.name.endswith(("-shm", "-wal"))
    }


def _ok(*args: object) -> str:
    rc, out, err = gpff(*args)
    assert rc == 0, f"gpff {' '.join(map(str, args))} failed after an accepted input: {err}"
    return out


@dataclass
class World:
    """Pristine campaigns, the working copies the fuzz changes, and what was accepted since their reset."""

    root: Path
    pristine: dict[str, Path] = field(default_factory=dict)
    working: dict[str, Path] = field(default_factory=dict)
    accepted: dict[str, list[str]] = field(default_factory=dict)
    counter: int = 0

    def reset(self, name: str) -> Path:
        """A fresh working copy of campaign ``name`` (after reporting on the old one)."""
        old = self.working.get(name)
        if old is not None:
            self.report(name)
            shutil.rmtree(old)
        self.counter += 1
        new = self.root / f"{name}-{self.counter}"
        shutil.copytree(self.pristine[name], new)
        self.working[name], self.accepted[name] = new, []
        return new

    def report(self, name: str) -> None:
        directory = self.working[name]
        if self.accepted.get(name):
            rc, _, err = gpff("campaign", "report", directory, "--out", self.root / "report")
            assert rc == 0, f"report failed after accepting {self.accepted[name]}: {err}"

    def file(self, suffix: str, data: bytes) -> Path:
        self.counter += 1
        path = self.root / "inputs" / f"{self.counter}{suffix}"
        path.write_bytes(data)
        return path


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> Iterator[World]:
    root = tmp_path_factory.mktemp("fuzz-commands")
    (root / "inputs").mkdir()
    w = World(root)
    for fmt in (".npz", ".mat", ".csv"):
        config = root / f"fx{fmt}.toml"
        config.write_text(_config(fmt), encoding="utf-8")
        w.pristine[fmt] = root / f"pristine{fmt}"
        _ok("campaign", "init", w.pristine[fmt], "--config", config)
        _ok("campaign", "next", w.pristine[fmt])
    (root / "beam.toml").write_text(_config("beam"), encoding="utf-8")
    w.pristine["append"] = root / "pristine-append"
    _ok("campaign", "init", w.pristine["append"], "--config", root / "beam.toml")
    _ok("campaign", "run", w.pristine["append"])
    yield w


# ----------------------------------------------------------------------------------------------- edits


@st.composite
def _edits(draw: st.DrawFn) -> list[tuple[str, float, int, bytes]]:
    """1-4 byte edits (kind, where as a fraction of the file, size, inserted bytes), applied to any good file."""
    kinds = st.sampled_from(["flip", "delete", "insert", "repeat", "cut"])
    one = st.tuples(kinds, st.floats(0, 1, exclude_max=True), st.integers(1, 64), st.binary(min_size=1, max_size=32))
    return draw(st.lists(one, min_size=1, max_size=4))


def _apply(edits: list[tuple[str, float, int, bytes]], good: bytes) -> bytes:
    data = bytearray(good)
    for kind, where, size, extra in edits:
        at = int(where * len(data))
        if kind == "flip" and data:
            data[min(at, len(data) - 1)] ^= size % 255 + 1
        elif kind == "delete":
            del data[at : at + size]
        elif kind == "insert":
            data[at:at] = extra
        elif kind == "repeat":
            data[at:at] = data[at : at + size] * (size % 8 + 1)
        else:
            del data[at:]
    return bytes(data)


_NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


def _with_extremes(choice: list[tuple[int, str]], text: str) -> str:
    """``text`` with the numbers picked by ``choice`` (index modulo their count, replacement) replaced."""
    numbers = list(_NUMBER.finditer(text))
    if not numbers:
        return text
    picked = {numbers[i % len(numbers)].start(): (numbers[i % len(numbers)], new) for i, new in choice}
    for _, (m, new) in sorted(picked.items(), reverse=True):
        text = text[: m.start()] + new + text[m.end() :]
    return text


_CHOICE = st.lists(st.tuples(st.integers(0, 10**6), st.sampled_from(EXTREMES)), min_size=1, max_size=3)


def _npy(descr: str, shape: tuple[int, ...], payload: bytes) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False, "shape": shape})
    return buf.getvalue() + payload


_DESCR = st.sampled_from(["<f8", ">f8", "<f4", "<f2", "|b1", "<c16", "<i8", "|O", "<U4", "|V8", "<M8[s]"])
_SHAPE = st.one_of(
    st.tuples(st.integers(0, 2**62)),
    st.tuples(st.integers(0, 2**31), st.integers(0, 2**31)),
    st.lists(st.integers(0, 40), max_size=4).map(tuple),
)
_HOSTILE = st.tuples(_DESCR, _SHAPE, st.binary(max_size=512))


def _hostile_npz(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, data in members.items():
            z.writestr(f"{name}.npy", data)
    return buf.getvalue()


# ---------------------------------------------------------------------------------------------- ingest


def _pending(directory: Path) -> Path | None:
    """The request file the campaign waits for, or None when it finished."""
    with Store.open(directory, readonly=True) as store:
        pending = store.requests("pending")
    return Path(pending[0].path) if pending else None


@functools.lru_cache(maxsize=4)
def _good_measurement(request: Path, fmt: str) -> bytes:
    """A plausible answer to ``request`` (1 µm of seeded noise), as the bytes of a ``fmt`` file."""
    req = read_request(request)
    error = np.random.default_rng(zlib.crc32(req.request_id.encode())).normal(scale=1e-6, size=req.reference.shape)
    path = request.parent.parent.parent / f"good{fmt}"
    path.unlink(missing_ok=True)
    write_measurement(path, Measurement(req.request_id, error, req.ts))
    data = path.read_bytes()
    path.unlink()
    return data


def _mat_extremes(request: Path, value: float, n: int, dtype: type, struct: bool, oned_as: str) -> bytes:
    """A .mat answer to ``request``: ``n`` samples (-1: N, -2: N - 1) of ``value`` as ``dtype``, maybe in a struct."""
    import scipy.io

    req = read_request(request)
    with np.errstate(invalid="ignore", over="ignore"):  # NaN/1e308 cast to int16/float32 on purpose
        error = np.full({-1: req.n_samples, -2: req.n_samples - 1}.get(n, n), value).astype(dtype)
    fields: dict[str, object] = {"request_id": req.request_id, "ts": req.ts, "unit": "m", "error": error}
    buf = io.BytesIO()
    scipy.io.savemat(buf, {"S": fields} if struct else fields, oned_as=oned_as)
    return buf.getvalue()


_MAT_EXTREMES = st.tuples(
    st.sampled_from([1e308, -1e308, 5e-324, np.nan, np.inf, 1e155, 0.0, 1e-250, 3e-7, -2e-4]),
    st.sampled_from([-1, -1, 0, 1, -2]),
    st.sampled_from([np.float64, np.float32, np.float16, np.int16, np.bool_, np.complex128]),
    st.booleans(),
    st.sampled_from(["row", "column"]),
)


def _measurement(recipe: tuple[str, object], request: Path, fmt: str) -> bytes:
    how, what = recipe
    if how == "mat":
        return _mat_extremes(request, *what)  # type: ignore[misc]
    good = _good_measurement(request, fmt)
    if how == "edits":
        return _apply(what, good)  # type: ignore[arg-type]
    if how == "extremes":  # .csv text (a .mat's numbers are binary: its extremes come from the byte edits)
        return _with_extremes(what, good.decode("utf-8")).encode("utf-8")  # type: ignore[arg-type]
    descr, shape, payload = what  # type: ignore[misc]
    with zipfile.ZipFile(io.BytesIO(good)) as z:
        members = {n[: -len(".npy")]: z.read(n) for n in z.namelist()}
    members["error"] = _npy(descr, shape, payload)
    return _hostile_npz(members)


_RECIPE = {
    ".npz": st.one_of(st.tuples(st.just("edits"), _edits()), st.tuples(st.just("hostile"), _HOSTILE)),
    ".mat": st.one_of(st.tuples(st.just("edits"), _edits()), st.tuples(st.just("mat"), _MAT_EXTREMES)),
    ".csv": st.one_of(st.tuples(st.just("edits"), _edits()), st.tuples(st.just("extremes"), _CHOICE)),
}
_EXAMPLES = {".npz": 450, ".mat": 350, ".csv": 450}


@pytest.mark.parametrize("fmt", [".npz", ".mat", ".csv"])
def test_ingest_refuses_cleanly_or_accepts_what_later_commands_process(fmt: str, world: World) -> None:
    directory = world.reset(fmt)
    request, before = _pending(directory), _files(directory)  # both change only when an input is accepted

    @settings(FUZZ, max_examples=_EXAMPLES[fmt])
    @given(recipe=_RECIPE[fmt])
    def one(recipe: tuple[str, object]) -> None:
        nonlocal directory, request, before
        if request is None:  # the campaign finished
            directory = world.reset(fmt)
            request, before = _pending(directory), _files(directory)
            assert request is not None
        path = world.file(fmt, _measurement(recipe, request, fmt))
        rc, out, err = gpff("campaign", "ingest", directory, path)
        _judge(rc, err, directory, before)
        if rc == 0:
            world.accepted[fmt].append(f"{path.name}: {out.strip()}")
            _ok("campaign", "status", directory)
            _ok("campaign", "next", directory)
            request, before = _pending(directory), _files(directory)

    one()
    world.report(fmt)


def _judge(rc: int, err: str, directory: Path, before: dict[str, bytes]) -> None:
    assert rc in (0, 2), err
    assert "Traceback" not in err
    if rc == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("gpff: error: ") and len(lines[0]) > 20, err
        after = _files(directory)
        changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
        assert not changed, f"a refused command changed {changed}: {err}"


# ---------------------------------------------------------------------------------------------- append

_ESTIMATES = b"# estimates\np,k_fa,k_fs\n0.01,0.157,1.5e-5\n-0.05,0.158,9e-6\n0.2,0.156,2e-5\n"
_GOOD_NPZ = _hostile_npz(
    {
        "positions": _npy("<f8", (2, 1), np.array([0.03, -0.12]).tobytes()),
        "estimates": _npy("<f8", (2, 2), np.array([0.157, 1.2e-5, 0.159, 1.6e-5]).tobytes()),
    }
)
_ESTIMATE_INPUT = st.one_of(
    st.tuples(st.just(".csv"), st.builds(lambda e: _apply(e, _ESTIMATES), _edits())),
    st.tuples(st.just(".csv"), st.builds(lambda c: _with_extremes(c, _ESTIMATES.decode()).encode(), _CHOICE)),
    st.tuples(st.just(".npz"), st.builds(lambda e: _apply(e, _GOOD_NPZ), _edits())),
    st.tuples(
        st.just(".npz"),
        st.builds(
            lambda p, e: _hostile_npz({"positions": _npy(*p), "estimates": _npy(*e)}),
            st.one_of(_HOSTILE, st.just(("<f8", (1, 1), np.array([0.07]).tobytes()))),
            st.one_of(_HOSTILE, st.tuples(st.just("<f8"), st.just((1, 2)), st.binary(min_size=16, max_size=16))),
        ),
    ),
)


def test_append_refuses_cleanly_or_accepts_what_later_commands_process(world: World) -> None:
    world.reset("append")

    @settings(FUZZ, max_examples=500)
    @given(case=_ESTIMATE_INPUT)
    def one(case: tuple[str, bytes]) -> None:
        if len(world.accepted["append"]) >= APPENDS_PER_RESET:
            world.reset("append")
        directory = world.working["append"]
        suffix, data = case
        path = world.file(suffix, data)
        before = _files(directory)  # (a copy of a small store: cheap)
        rc, out, err = gpff("campaign", "append", directory, path)
        _judge(rc, err, directory, before)
        if rc == 0:
            world.accepted["append"].append(f"{path.name}: {out.strip()}")
            _ok("campaign", "status", directory)
            _files(directory)

    one()
    world.report("append")


# ------------------------------------------------------------------------------------------------ TOML


def _nested(kind: str, depth: int) -> str:
    """The beam configuration with a value nested ``depth`` levels deep (arrays, inline tables or kernels)."""
    text = _config("beam")
    if kind == "arrays":
        return text + "\n[extra]\nx = " + "[" * depth + "1" + "]" * depth + "\n"
    if kind == "inline":
        return text + "\n[extra]\nx = " + "{a = " * depth + "1" + "}" * depth + "\n"
    kernel = '{ type = "rbf", length_scale = 0.1, variance = 1e-6 }'
    for _ in range(depth):
        kernel = f'{{ type = "reflective", axes = [0], center = 0.0, base = {kernel} }}'
    return re.sub(r"kernels = \[.*?\n\]", lambda _: f"kernels = [{kernel}]", text, count=1, flags=re.DOTALL)


def _line_replaced(index: int, line: str) -> str:
    lines = _config("beam").splitlines()
    lines[index % len(lines)] = line
    return "\n".join(lines) + "\n"


_TOML = st.one_of(
    st.builds(lambda c: _with_extremes(c, _config("beam")), _CHOICE),
    st.builds(lambda e: _apply(e, _config("beam").encode()).decode("utf-8", "replace"), _edits()),
    st.builds(_nested, st.sampled_from(["arrays", "inline", "kernels"]), st.sampled_from([2, 7, 8, 9, 40, 400, 5000])),
    st.builds(
        _line_replaced,
        st.integers(0, 10**6),
        st.sampled_from(["", "[gp]", "x = 1", "kernels = [[[[1]]]]", "n_restarts = 1e12", "derivatives = [2, 1e11]"]),
    ),
)


@settings(FUZZ, max_examples=400)
@given(text=_TOML)
def test_init_refuses_cleanly_or_accepts_what_later_commands_process(text: str, world: World) -> None:
    config = world.file(".toml", text.encode("utf-8"))
    world.counter += 1
    directory = world.root / f"init-{world.counter}"
    rc, _, err = gpff("campaign", "init", directory, "--config", config)
    assert rc in (0, 2) and "Traceback" not in err, err
    if rc == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("gpff: error: "), err
        assert not directory.exists(), f"a refused init left {directory}"
        return
    _ok("campaign", "status", directory)
    _ok("campaign", "report", directory)
    shutil.rmtree(directory)
