"""MATLAB level-5 ``.mat`` files (``save -v7``), one variable per field.

The reader lists the variables and their claimed shapes first (:func:`scipy.io.whosmat`,
which reads only their headers) and refuses a file whose variables claim more than the size
limit, before scipy allocates them.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from gpff.signals_io.datatypes import MAX_FILE_BYTES, SignalFileError
from gpff.signals_io.fields import SignalFields, check_file_size

#: bytes per element of each MATLAB class as scipy loads it (char: numpy unicode, 4 bytes per character)
_CLASS_BYTES = {"single": 4, "int8": 1, "uint8": 1, "int16": 2, "uint16": 2, "int32": 4, "uint32": 4, "char": 4}


def encode_mat(fields: Mapping[str, object]) -> bytes:
    """Bytes of a level-5 MAT file holding one variable per field."""
    buf = io.BytesIO()
    # numbers as doubles (MATLAB integer classes are awkward), vectors as columns
    mat = {k: (v if isinstance(v, str) else np.asarray(v, dtype=float)) for k, v in fields.items()}
    import scipy.io  # here: a process reading .csv or .npz files does not import it (0.2 s)

    scipy.io.savemat(buf, mat, format="5", oned_as="column")
    return buf.getvalue()


def load_mat_fields(path: Path, max_bytes: int = MAX_FILE_BYTES) -> SignalFields:
    """The variables of a MAT file as the fields of a signal file.

    Raises
    ------
    SignalFileError
        MAT v7.3 (HDF5), a damaged or truncated file, or variables claiming more than ``max_bytes``
        (default :data:`~gpff.signals_io.MAX_FILE_BYTES`) together.
    """
    check_file_size(path, max_bytes)
    import scipy.io  # here: a process reading .csv or .npz files does not import it (0.2 s)

    try:
        claimed = sum(math.prod(shape) * _CLASS_BYTES.get(cls, 8) for _, shape, cls in scipy.io.whosmat(path))
        if claimed > max_bytes:
            raise SignalFileError(
                path,
                f"the variables claim {claimed} bytes, but a file may hold at most {max_bytes} bytes",
                "split the data into several files, or copy the file again if it is damaged",
            )
        fields = scipy.io.loadmat(path, squeeze_me=False, chars_as_strings=True, mat_dtype=False)
    except SignalFileError:
        raise
    except NotImplementedError as exc:  # MATLAB v7.3 (HDF5)
        raise SignalFileError(path, f"unsupported MAT-file version ({exc})", "save it with save(..., '-v7')") from exc
    except Exception as exc:
        # scipy's MAT parser reports damaged files through many exception types
        # (MatReadError, ValueError, OSError "could not read bytes", IndexError,
        # zlib.error, ...), and a data element claiming more bytes than its variable's
        # shape (up to 4 GiB) as a MemoryError; any failure of these parsing
        # calls means the bytes are not a readable MAT file.
        raise SignalFileError(
            path,
            f"cannot read the MAT file ({type(exc).__name__}: {exc})",
            "the file is corrupted or truncated: copy it again",
        ) from exc
    variables = {k: v for k, v in fields.items() if not k.startswith("__")}
    structs = [k for k, v in variables.items() if isinstance(v, np.ndarray) and v.dtype.names is not None]
    if structs:
        raise SignalFileError(
            path,
            f"variable {structs[0]!r} is a MATLAB struct (fields {', '.join(variables[structs[0]].dtype.names)}): "
            "the file must hold one variable per field, not a struct of them",
            f"save it with save(file, '-struct', '{structs[0]}', '-v7'), which writes the struct's fields as variables",
        )
    return SignalFields(path, variables, None)
