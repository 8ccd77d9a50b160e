"""NumPy ``.npz`` files: one ``.npy`` array per field, strings as 0-d unicode arrays, never unpickled.

The reader does not use :func:`numpy.load`: it opens the zip archive itself and reads each
member's ``.npy`` header first (:mod:`numpy.lib.format`), so that a member claiming a huge shape,
a dtype holding Python objects (which would need unpickling) or records, or a size that does not
match its bytes is refused before any of its data is read or allocated. The archive's CRC of
every member is verified as its data is read.
"""

from __future__ import annotations

import io
import lzma
import math
import os
import struct
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import IO

import numpy as np
import numpy.lib.format as npy

from gpff.signals_io.datatypes import MAX_FILE_BYTES, SignalFileError
from gpff.signals_io.fields import SignalFields, check_file_size

_NPY_MAGIC = b"\x93NUMPY"
_LOCAL_HEADER_BYTES = 30  # of a zip member, before its name and extra field
_DESCRIPTOR_BYTES = 24  # largest data descriptor after a member's data (signature, CRC, two zip64 sizes)
_DAMAGED = "the file is corrupted or truncated: copy it again"
#: every failure of the zip, decompression and .npy header layers on damaged bytes (RuntimeError: an encrypted member)
_ARCHIVE_ERRORS = (
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    zlib.error,
    lzma.LZMAError,
    EOFError,
    OSError,
    ValueError,
    RuntimeError,
    NotImplementedError,
    KeyError,
    struct.error,
)


def encode_npz(fields: Mapping[str, object]) -> bytes:
    """Bytes of an ``.npz`` archive holding one array per field (written with :func:`numpy.savez`)."""
    buf = io.BytesIO()
    arrays = {k: np.asarray(v) for k, v in fields.items()}
    # numpy's stub gives savez a keyword allow_pickle: bool, which mypy matches against **arrays
    np.savez(buf, **arrays)  # type: ignore[arg-type]
    return buf.getvalue()


def load_npz(
    path: str | os.PathLike[str], *, max_bytes: int = MAX_FILE_BYTES, max_rows: int | None = None
) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` archive, by field name, each checked from its header before it is read.

    Parameters
    ----------
    path
        The archive (as written by :func:`numpy.savez` or :func:`numpy.savez_compressed`).
    max_bytes
        Largest file size on disk and largest total array data the headers may claim, bytes
        (default :data:`~gpff.signals_io.MAX_FILE_BYTES`).
    max_rows
        Largest first dimension (rows) a header may claim for any array; None: no such limit.

    Returns
    -------
    dict of str to numpy.ndarray
        Read-only arrays in their stored dtype and shape (C or Fortran order, either byte order).

    Raises
    ------
    SignalFileError
        Not an ``.npz`` archive (e.g. a single ``.npy`` file), a damaged or truncated archive
        (bad CRC, damaged deflate stream), a member that is not a ``.npy`` array or is given
        twice, an object or record dtype, or claimed sizes above ``max_bytes`` (or rows above
        ``max_rows``).
    FileNotFoundError
        The file does not exist.
    """
    path = Path(path)
    check_file_size(path, max_bytes)
    with open(path, "rb") as fh:
        if fh.read(len(_NPY_MAGIC)) == _NPY_MAGIC:
            raise SignalFileError(
                path,
                "this is a single .npy array (numpy.save), not an .npz archive",
                "save the fields with numpy.savez(file, name=array, ...)",
            )
    arrays: dict[str, np.ndarray] = {}
    budget = max_bytes
    try:
        with zipfile.ZipFile(path) as archive:
            _check_layout(path, archive)
            for info in archive.infolist():
                key = _member_key(path, info, arrays)
                with archive.open(info) as member:
                    arrays[key] = _read_member(path, key, member, info.file_size, budget, max_bytes, max_rows)
                budget -= arrays[key].nbytes
    except SignalFileError:
        raise
    except _ARCHIVE_ERRORS as exc:
        kind = (
            type(exc).__qualname__
            if type(exc).__module__ == "builtins"
            else f"{type(exc).__module__}.{type(exc).__qualname__}"
        )
        raise SignalFileError(path, f"cannot read the .npz archive ({kind}: {exc})", _DAMAGED) from exc
    return arrays


def load_npz_fields(path: Path, max_bytes: int = MAX_FILE_BYTES) -> SignalFields:
    """:func:`load_npz` as the fields of a signal file."""
    return SignalFields(path, load_npz(path, max_bytes=max_bytes), None)


def _check_layout(path: Path, archive: zipfile.ZipFile) -> None:
    """Every byte before the zip directory belongs to a member the directory lists.

    A damaged directory (e.g. a comment length that swallows the entries after it) can list
    fewer members than the archive holds, and zipfile then lists only those, silently;
    an optional field (``control``) would go missing unnoticed. Members must follow each
    other, each local header right after the previous member's data (and its data
    descriptor, at most 24 bytes); no member fits in such a gap.
    """
    end = 0
    with open(path, "rb") as fh:
        for info in sorted(archive.infolist(), key=lambda i: i.header_offset):
            if not 0 <= info.header_offset - end <= _DESCRIPTOR_BYTES:
                break
            fh.seek(info.header_offset)
            local = fh.read(_LOCAL_HEADER_BYTES)
            if len(local) != _LOCAL_HEADER_BYTES or local[:4] != b"PK\x03\x04":
                break
            name_length, extra_length = struct.unpack("<HH", local[26:30])
            end = info.header_offset + _LOCAL_HEADER_BYTES + name_length + extra_length + info.compress_size
        else:
            if 0 <= archive.start_dir - end <= _DESCRIPTOR_BYTES:
                return
    raise SignalFileError(
        path, f"the zip directory does not list every member of the archive (bytes from {end} on)", _DAMAGED
    )


def _member_key(path: Path, info: zipfile.ZipInfo, seen: Mapping[str, object]) -> str:
    name = info.filename
    if not name.endswith(".npy") or info.is_dir():
        raise SignalFileError(
            path, f"archive member {name!r} is not a .npy array", "write the archive with numpy.savez"
        )
    key = name[: -len(".npy")]
    if key in seen:
        raise SignalFileError(path, f"the archive holds field {key!r} twice", "write the archive with numpy.savez")
    return key


def _read_member(
    path: Path, key: str, member: IO[bytes], member_size: int, budget: int, max_bytes: int, max_rows: int | None
) -> np.ndarray:
    """Array of one archive member: its header is checked before its data (at most ``budget`` bytes) is read."""
    version = npy.read_magic(member)
    if version == (1, 0):
        shape, fortran_order, dtype = npy.read_array_header_1_0(member)
    elif version in ((2, 0), (3, 0)):
        # 3.0 differs from 2.0 only in the header's text encoding (UTF-8 for non-ASCII record field
        # names); every dtype accepted below has an ASCII header, so the 2.0 reader reads it exactly
        shape, fortran_order, dtype = npy.read_array_header_2_0(member)
    else:
        raise SignalFileError(
            path, f"cannot read field {key!r}: unknown .npy format version {version[0]}.{version[1]}", _DAMAGED
        )
    header_size = member.tell()
    if dtype.hasobject:
        raise SignalFileError(
            path,
            f"cannot read field {key!r}: it holds Python objects (dtype {dtype}), which gpff never unpickles",
            "store numbers as float arrays and text as plain strings (numpy.savez without dtype=object)",
        )
    if dtype.kind == "V" or dtype.subdtype is not None or dtype.itemsize == 0:
        raise SignalFileError(
            path,
            f"cannot read field {key!r}: dtype {dtype} is not a plain number or string type",
            "store each field as its own float array or string",
        )
    if any(n < 0 for n in shape):
        raise SignalFileError(path, f"field {key!r}: the .npy header claims the negative shape {shape}", _DAMAGED)
    if max_rows is not None and shape and shape[0] > max_rows:
        raise SignalFileError(
            path,
            f"field {key!r}: the .npy header claims {shape[0]} rows (shape {shape}), more than the {max_rows} "
            "rows a file of this kind may hold",
            "split the data into several files",
        )
    nbytes = math.prod(shape) * dtype.itemsize  # Python integers: no overflow
    if nbytes > budget:
        raise SignalFileError(
            path,
            f"field {key!r}: the .npy header claims shape {shape} of {dtype} ({nbytes} bytes), but the arrays "
            f"of a file may hold at most {max_bytes} bytes together",
            "split the data into several files, or copy the file again if it is damaged",
        )
    if header_size + nbytes != member_size:
        raise SignalFileError(
            path,
            f"field {key!r}: the .npy header claims shape {shape} of {dtype} ({nbytes} bytes) but the "
            f"archive member holds {member_size - header_size} bytes of data",
            _DAMAGED,
        )
    data = member.read(nbytes)
    if len(data) != nbytes or member.read(1):
        raise SignalFileError(path, f"field {key!r}: the array data is incomplete", _DAMAGED)
    flat = np.frombuffer(data, dtype=dtype)
    return flat.reshape(shape[::-1]).T if fortran_order else flat.reshape(shape)
