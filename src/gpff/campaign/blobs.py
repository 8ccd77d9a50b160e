"""Compressed, checksummed array blobs for the campaign store (no pickle).

Layout: ``b"GPFA1"`` · 4-byte little-endian header length · JSON header
``{"dtype": "<f8", "shape": [...], "sha256": hex of the raw bytes}`` · zlib
data of the C-ordered little-endian array.
"""

from __future__ import annotations

import hashlib
import json
import math
import struct
import zlib

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["CorruptBlobError", "decode_array", "encode_array"]

_MAGIC = b"GPFA1"
_DTYPES = {"<f8", "<i8"}
#: Largest array a blob may hold, bytes (a trial's signal of 10⁷ samples is 80 MB).
MAX_BYTES = 2**31


class CorruptBlobError(ValueError):
    """A stored array failed its integrity check."""


def encode_array(value: ArrayLike) -> bytes:
    """Encode a float64 (or int64) array as a compressed, checksummed blob."""
    arr = np.asarray(value)
    arr = arr.astype("<i8" if np.issubdtype(arr.dtype, np.integer) else "<f8", copy=False)
    raw = np.ascontiguousarray(arr).tobytes()
    header = json.dumps(
        {"dtype": arr.dtype.str, "shape": list(arr.shape), "sha256": hashlib.sha256(raw).hexdigest()}
    ).encode()
    return _MAGIC + struct.pack("<I", len(header)) + header + zlib.compress(raw, 6)


def decode_array(blob: bytes) -> NDArray[np.float64]:
    """Decode :func:`encode_array` output, verifying the checksum.

    Raises
    ------
    CorruptBlobError
        On a wrong magic, malformed header, decompression error, size or
        checksum mismatch.
    """
    if not isinstance(blob, (bytes, bytearray, memoryview)):
        raise CorruptBlobError(f"stored array is a {type(blob).__name__}, not a gpff array blob")
    blob = bytes(blob)
    try:
        if not blob.startswith(_MAGIC):
            raise CorruptBlobError("not a gpff array blob (bad magic)")
        (n,) = struct.unpack("<I", blob[len(_MAGIC) : len(_MAGIC) + 4])
        start = len(_MAGIC) + 4
        header = json.loads(blob[start : start + n])
        if not isinstance(header, dict):
            raise CorruptBlobError("stored array has a malformed header (not a JSON object)")
        shape_list = header.get("shape")
        if not isinstance(shape_list, list) or not all(type(s) is int and s >= 0 for s in shape_list):
            raise CorruptBlobError(f"stored array has a malformed shape {shape_list!r:.60}")
        size = 8 * math.prod(shape_list)  # bytes the header claims: decompressed no further (no zip bomb)
        if size > MAX_BYTES:
            raise CorruptBlobError(f"stored array claims {size} bytes, more than the {MAX_BYTES} a store holds")
        inflate = zlib.decompressobj()
        raw = inflate.decompress(blob[start + n :], size + 1)
        if not inflate.eof or inflate.unused_data:
            raise CorruptBlobError("stored array is corrupted: its compressed data are truncated or followed by junk")
    except CorruptBlobError:
        raise
    except (struct.error, json.JSONDecodeError, zlib.error, UnicodeDecodeError) as exc:
        raise CorruptBlobError(f"stored array is corrupted: {exc}") from None
    if header.get("dtype") not in _DTYPES:
        raise CorruptBlobError(f"stored array has unsupported dtype {header.get('dtype')!r}")
    if hashlib.sha256(raw).hexdigest() != header.get("sha256"):
        raise CorruptBlobError("stored array failed its sha256 checksum")
    shape = tuple(shape_list)
    arr = np.frombuffer(raw, dtype=header["dtype"])
    if 8 * arr.size != size:  # size: the bytes the shape claims (math.prod of Python ints: no overflow)
        raise CorruptBlobError("stored array size does not match its shape")
    return arr.reshape(shape).copy()
