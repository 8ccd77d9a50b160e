"""``gpff campaign append DIR FILE`` against hostile and damaged estimate files, as an attacker writes them.

The estimates reader uses the loaders and checks of the measurement files (gpff.signals_io):
every bad file gives exit status 2, one line ``gpff: error: …`` naming the file and the problem,
no traceback, and the store row for row as before; every good file keeps every row. The
campaign of the template learns 2 parameters (k_fa, k_fs) over a 1-d position.
"""

from __future__ import annotations

import io
import pickle
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from gpff.campaign.store import Store

ROWS = ["0.01,0.157,1.5e-5", "-0.05,0.158,9e-6", "0.2,0.156,2e-5"]
VALUES = np.array([[0.01, 0.157, 1.5e-5], [-0.05, 0.158, 9e-6], [0.2, 0.156, 2e-5]])


@pytest.fixture
def fresh(tmp_path, campaign_config, gpff):
    """A new simulated campaign (estimates can be appended before any trial)."""
    directory = tmp_path / "c"
    assert gpff("campaign", "init", directory, "--config", campaign_config())[0] == 0
    return directory


def _estimates(directory: Path) -> np.ndarray:
    """The appended rows (position, k_fa, k_fs) in the store, in order."""
    with Store.open(directory) as store:
        return np.array([np.concatenate([r.position, r.theta]) for r in store.estimates()]).reshape(-1, 3)


def _npy(header: dict[str, object], data: bytes) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, header)
    return buf.getvalue() + data


def _array(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, arr, allow_pickle=arr.dtype.hasobject)
    return buf.getvalue()


def _npz(path: Path, compression: int = zipfile.ZIP_STORED, **members: bytes) -> Path:
    with zipfile.ZipFile(path, "w", compression) as z:
        for name, data in members.items():
            z.writestr(f"{name}.npy", data)
    return path


# ----------------------------------------------------------------------------- CSV files that keep every row


@pytest.mark.parametrize(
    "data",
    [
        ("\n".join(ROWS) + "\n").encode(),
        ("\ufeff" + "\r\n".join(ROWS) + "\r\n").encode(),  # Excel's "CSV UTF-8": a byte-order mark and CRLF
        ("\n".join(f" {r.replace(',', ' , ')}  " for r in ROWS) + "\n").encode(),  # spaces around the cells
        ("\ufeffp_m,k_fa,k_fs\r\n" + "\r\n".join(ROWS) + "\r\n").encode(),  # a header row after the BOM
        ("# production log\n# note: x\n# note: y\n" + "\n".join(ROWS) + "\n").encode(),  # comments, not fields
    ],
    ids=["lf", "bom-crlf", "spaces", "bom-header", "comments"],
)
def test_a_csv_keeps_every_row(data, fresh, tmp_path, gpff):
    path = tmp_path / "est.csv"
    path.write_bytes(data)
    rc, out, err = gpff("campaign", "append", fresh, path)
    assert rc == 0, err
    assert "appended 3 estimate(s)" in out
    np.testing.assert_array_equal(_estimates(fresh), VALUES)


def test_a_one_row_file_appends_its_row(fresh, tmp_path, gpff):
    path = tmp_path / "one.csv"
    path.write_bytes(("\ufeff" + ROWS[1] + "\r\n").encode())
    rc, out, err = gpff("campaign", "append", fresh, path)
    assert rc == 0 and "appended 1 estimate(s)" in out, err
    np.testing.assert_array_equal(_estimates(fresh), VALUES[1:2])


# ----------------------------------------------------------------------------- bad CSV files


BAD_CSV = [
    (
        "typo-first-row",
        "1e-6x,0.157,1.5e-5\n" + "\n".join(ROWS[1:]) + "\n",
        ["line 1 (data row 1), column 1", "'1e-6x'"],
    ),
    ("typo-one-row", "1e-6x,0.157,1.5e-5\n", ["line 1 (data row 1), column 1", "'1e-6x'", "not a number"]),
    ("bom-typo", "\ufeff0.01,0.157,1.5e-5x\r\n" + "\r\n".join(ROWS[1:]) + "\r\n", ["line 1", "column 3", "'1.5e-5x'"]),
    ("typo-last-row", "\n".join(ROWS[:2]) + "\n0.2,0.156,2e-5.\n", ["line 3 (data row 3), column 3", "'2e-5.'"]),
    ("typo-under-header", "p,a,b\n0.01,O.157,1.5e-5\n", ["line 2 (data row 1), column 2 ('a')", "'O.157'"]),
    ("underscore-number", "\n".join(ROWS[:2]) + "\n0.2,0_156,2e-5\n", ["line 3", "'0_156'"]),
    ("header-only", "p_m,k_fa,k_fs\n", ["no estimates", "header row (line 1)", "no rows of numbers"]),
    ("header-only-bom-crlf", "\ufeffp_m,k_fa,k_fs\r\n", ["no estimates", "header row (line 1)"]),
    ("comments-only", "# nothing yet\n", ["no estimates"]),
    ("empty", "", ["no estimates"]),
    ("wrong-width", "0.01,0.157\n", ["1 position + 2 estimate columns", "2 column(s)"]),
    ("ragged", "0.01,0.157,1.5e-5\n0.02,0.157\n", ["line 2 has 2 cells but line 1 has 3 columns"]),
    ("semicolons", "0,01;0,157;1,5e-5\n", ["line 1 (data row 1), column 2", "'01;0'", "use ',' between cells"]),
    ("cut-last-line", "\n".join(ROWS)[:-2], ["truncated", "line break"]),
    ("nan", "0.01,nan,1.5e-5\n", ["NaN or infinite", "row(s) 1"]),
    ("outside-domain", "0.9,0.157,1.5e-5\n", ["inside the domain"]),
]


@pytest.mark.parametrize("text, words", [c[1:] for c in BAD_CSV], ids=[c[0] for c in BAD_CSV])
def test_a_bad_csv_is_refused_naming_the_problem(text, words, fresh, tmp_path, gpff, store_dump, user_error):
    path = tmp_path / "bad.csv"
    path.write_bytes(text.encode())
    before = store_dump(fresh)
    rc, _, err = gpff("campaign", "append", fresh, path)
    user_error(rc, err, *words)
    assert store_dump(fresh) == before


def test_a_latin1_csv_is_refused(fresh, tmp_path, gpff, user_error):
    path = tmp_path / "latin1.csv"
    path.write_bytes("p (µm),a,b\n0.01,0.157,1.5e-5\n".encode("latin-1"))
    rc, _, err = gpff("campaign", "append", fresh, path)
    user_error(rc, err, "latin1.csv", "not UTF-8")


# ----------------------------------------------------------------------------- npz files


def test_fortran_order_big_endian_and_float32_arrays_keep_their_values(fresh, tmp_path, gpff):
    positions = VALUES[:, :1].astype(">f8")
    estimates = np.asfortranarray(VALUES[:, 1:].astype(np.float32))
    path = _npz(tmp_path / "ok.npz", zipfile.ZIP_DEFLATED, positions=_array(positions), estimates=_array(estimates))
    rc, out, err = gpff("campaign", "append", fresh, path)
    assert rc == 0 and "appended 3 estimate(s)" in out, err
    np.testing.assert_array_equal(_estimates(fresh)[:, :1], VALUES[:, :1])
    np.testing.assert_array_equal(_estimates(fresh)[:, 1:], VALUES[:, 1:].astype(np.float32).astype(float))


def _huge(tmp_path: Path) -> Path:
    """1 KB whose positions claim shape (2**50, 1): 8 PiB for numpy.load."""
    header = {"descr": "<f8", "fortran_order": False, "shape": (2**50, 1)}
    return _npz(tmp_path / "huge.npz", positions=_npy(header, b"\0" * 64), estimates=_array(np.zeros((1, 2))))


def _damaged_deflate(tmp_path: Path) -> Path:
    rng = np.random.default_rng(5)
    good = _npz(
        tmp_path / "good.npz",
        zipfile.ZIP_DEFLATED,
        positions=_array(rng.uniform(-0.2, 0.2, (50, 1))),
        estimates=_array(rng.normal(size=(50, 2))),
    )
    data = bytearray(good.read_bytes())
    start = data.index(b"positions.npy") + len("positions.npy")
    data[start + 30 : start + 38] = b"\x00\xff\x13\x37\xc0\xde\xff\x00"  # inside the deflate stream
    path = tmp_path / "deflate.npz"
    path.write_bytes(bytes(data))
    return path


def _renamed_npy(tmp_path: Path) -> Path:
    np.save(tmp_path / "est.npy", VALUES)
    return (tmp_path / "est.npy").rename(tmp_path / "renamed.npz")


class _Payload:
    """Unpickling it creates the file ``marker`` (it must never happen)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


def _pickled(tmp_path: Path) -> Path:
    payload = pickle.dumps(_Payload(tmp_path / "pwned"))
    header = {"descr": "|O", "fortran_order": False, "shape": (1, 1)}
    return _npz(tmp_path / "obj.npz", positions=_npy(header, payload), estimates=_array(np.zeros((1, 2))))


def _float16(tmp_path: Path) -> Path:
    return _npz(
        tmp_path / "half.npz", positions=_array(VALUES[:, :1]), estimates=_array(VALUES[:, 1:].astype(np.float16))
    )


def _record(tmp_path: Path) -> Path:
    rec = np.zeros(3, dtype=[("k_fa", "<f8"), ("k_fs", "<f8")])
    return _npz(tmp_path / "rec.npz", positions=_array(VALUES[:, :1]), estimates=_array(rec))


def _truncated(tmp_path: Path) -> Path:
    np.savez(tmp_path / "full.npz", positions=VALUES[:, :1], estimates=VALUES[:, 1:])
    path = tmp_path / "cut.npz"
    path.write_bytes((tmp_path / "full.npz").read_bytes()[:-30])
    return path


def _missing_array(tmp_path: Path) -> Path:
    np.savez(tmp_path / "half.npz", positions=VALUES[:, :1])
    return tmp_path / "half.npz"


def _size_mismatch(tmp_path: Path) -> Path:
    header = {"descr": "<f8", "fortran_order": False, "shape": (3, 2)}
    return _npz(tmp_path / "short.npz", positions=_array(VALUES[:, :1]), estimates=_npy(header, b"\0" * 16))


BAD_NPZ = [
    (_huge, ["huge.npz", "'positions'", "claims 1125899906842624 rows", "more than the 1000000 rows"]),
    (_damaged_deflate, ["deflate.npz", "cannot read the .npz archive", "zlib.error", "corrupted or truncated"]),
    (_renamed_npy, ["renamed.npz", "single .npy array", "numpy.savez"]),
    (_pickled, ["obj.npz", "'positions'", "Python objects", "never unpickles"]),
    (_float16, ["half.npz", "'estimates'", "float16", "float64"]),
    (_record, ["rec.npz", "'estimates'", "not a plain number"]),
    (_truncated, ["cut.npz", "corrupted or truncated"]),
    (_missing_array, ["half.npz", "missing array(s) estimates"]),
    (_size_mismatch, ["short.npz", "'estimates'", "48 bytes", "holds 16 bytes"]),
]


@pytest.mark.parametrize("make, words", BAD_NPZ, ids=[m[0].__name__.strip("_") for m in BAD_NPZ])
def test_a_bad_npz_is_refused_naming_the_problem(make, words, fresh, tmp_path, gpff, store_dump, user_error):
    path = make(tmp_path)
    before = store_dump(fresh)
    rc, _, err = gpff("campaign", "append", fresh, path)
    user_error(rc, err, *words)
    assert store_dump(fresh) == before
    assert not (tmp_path / "pwned").exists()


def test_the_pickle_payload_is_live(tmp_path):
    """The object array's payload does run when unpickled: its refusal above is what kept it from running."""
    _pickled(tmp_path)
    with zipfile.ZipFile(tmp_path / "obj.npz") as z, z.open("positions.npy") as fh:
        np.lib.format.read_magic(fh)
        np.lib.format.read_array_header_1_0(fh)
        pickle.loads(fh.read())
    assert (tmp_path / "pwned").exists()


# ----------------------------------------------------------------------------- the real command line


def _cli(*args: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "gpff.cli", *map(str, args)], capture_output=True, text=True)


def test_append_in_a_subprocess_gives_one_line_and_no_traceback(fresh, tmp_path):
    path = _huge(tmp_path)
    proc = _cli("campaign", "append", fresh, path)
    assert proc.returncode == 2 and proc.stdout == "", proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"gpff: error: {path}: "), proc.stderr
    assert "claims 1125899906842624 rows" in lines[0]


def test_ingest_refuses_a_measurement_claiming_a_huge_shape(tmp_path, campaign_config, gpff, store_dump, user_error):
    """The same loader serves ingest: a 1 KB measured file claiming 8 PiB is one line, not a MemoryError."""
    directory = tmp_path / "real"
    assert gpff("campaign", "init", directory, "--config", campaign_config("fx.toml", ".npz"))[0] == 0
    rc, out, _ = gpff("campaign", "next", directory)
    assert rc == 0
    rid = Path(out.strip()).name.removesuffix(".request.npz")
    header = {"descr": "<f8", "fortran_order": False, "shape": (2**50,)}
    path = _npz(
        directory / "inbox" / f"{rid}.measured.npz",
        request_id=_array(np.array(rid)),
        ts=_array(np.array(1e-3)),
        unit=_array(np.array("m")),
        error=_npy(header, b"\0" * 64),
    )
    before = store_dump(directory)
    rc, _, err = gpff("campaign", "ingest", directory, path)
    user_error(rc, err, f"{rid}.measured.npz", "'error'", "claims shape (1125899906842624,)")
    assert store_dump(directory) == before


def _npz_claiming(path: Path, rows: int) -> None:
    """An .npz whose ``positions`` header claims (rows, 1) doubles, with no data behind it (a few hundred bytes)."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (rows, 1)})
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("positions.npy", header.getvalue())
        z.writestr("estimates.npy", header.getvalue())


def test_an_estimates_file_holds_at_most_the_stated_number_of_rows(tmp_path):
    from gpff.campaign.estimates_io import MAX_ESTIMATE_ROWS, read_estimates
    from gpff.signals_io import SignalFileError

    assert MAX_ESTIMATE_ROWS >= 10**5
    claim = tmp_path / "claim.npz"
    _npz_claiming(claim, MAX_ESTIMATE_ROWS + 1)
    with pytest.raises(
        SignalFileError, match=f"claims {MAX_ESTIMATE_ROWS + 1} rows .* more than the {MAX_ESTIMATE_ROWS}"
    ):
        read_estimates(claim, 1, 2)
    many = tmp_path / "many.csv"
    many.write_text("0.01,0.157,1.5e-5\n" * (MAX_ESTIMATE_ROWS + 1))
    with pytest.raises(SignalFileError, match=f"{MAX_ESTIMATE_ROWS + 1} rows, more than the {MAX_ESTIMATE_ROWS}"):
        read_estimates(many, 1, 2)
    # exactly the maximum is read, every row of it
    rng = np.random.default_rng(5)
    full = tmp_path / "full.npz"
    np.savez(
        full,
        positions=rng.uniform(-0.2, 0.2, (MAX_ESTIMATE_ROWS, 1)),
        estimates=rng.normal(size=(MAX_ESTIMATE_ROWS, 2)),
    )
    positions, estimates = read_estimates(full, 1, 2)
    assert positions.shape == (MAX_ESTIMATE_ROWS, 1) and estimates.shape == (MAX_ESTIMATE_ROWS, 2)


def test_append_refuses_a_file_above_the_row_limit_before_reading_it(fresh, tmp_path, gpff, user_error):
    from gpff.campaign.estimates_io import MAX_ESTIMATE_ROWS

    claim = tmp_path / "claim.npz"
    _npz_claiming(claim, 2**50)
    before = (fresh / "campaign.sqlite").read_bytes()
    rc, _, err = gpff("campaign", "append", fresh, claim)
    user_error(rc, err, f"more than the {MAX_ESTIMATE_ROWS} rows", "split the data")
    assert (fresh / "campaign.sqlite").read_bytes() == before
