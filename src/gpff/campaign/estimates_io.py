"""Reading parameter estimates gathered during normal operation (continuous learning).

Two formats, read by the loaders and checks of the measurement files (:mod:`gpff.signals_io`:
size limit, header checks before allocation, dtype judgement, strict CSV numbers):

At most :data:`MAX_ESTIMATE_ROWS` estimates per file.

- ``.npz`` with arrays ``positions`` (n, d) in m and ``estimates`` (n, nθ) in the
  parameters' units: integers or floats of at least 32 bits (no booleans, complex
  numbers, text, float16 or pickled objects);
- ``.csv`` (UTF-8, with or without a byte-order mark): ``#`` comment lines, an optional
  header row, then n rows of d position columns (m) followed by nθ estimate columns. The
  first row is a header row only if every cell of it is a column name (not a number,
  starting with a letter or ``_``), so a headerless file keeps every row and a mistyped
  number in the first row is refused, naming its line and column. The last line must end
  with a line break: a file cut inside its last number would otherwise be read as a
  shorter, wrong number.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gpff.signals_io import SignalFileError, load_npz, read_csv_table, real_array

__all__ = ["MAX_ESTIMATE_ROWS", "read_estimates"]

Array = NDArray[np.float64]

#: Most estimates (rows) one file may hold, judged from the ``.npy`` header or the CSV line count
#: before any number is read: 10⁶ rows of a 2-D position and 5 parameters are 56 MB of doubles.
#: Larger exports are split into several files (each appended once, in one transaction).
MAX_ESTIMATE_ROWS = 1_000_000


def _from_npz(path: Path) -> tuple[Array, Array]:
    arrays = load_npz(path, max_rows=MAX_ESTIMATE_ROWS)
    missing = {"positions", "estimates"} - set(arrays)
    if missing:
        raise SignalFileError(
            path,
            f"missing array(s) {', '.join(sorted(missing))}",
            "save numpy.savez(file, positions=(n, d) array in m, estimates=(n, nθ) array)",
        )
    return real_array(path, "positions", arrays["positions"]), real_array(path, "estimates", arrays["estimates"])


def _from_csv(path: Path, dim: int, n_parameters: int) -> tuple[Array, Array]:
    try:
        table = read_csv_table(path, max_rows=MAX_ESTIMATE_ROWS)
    except SignalFileError as exc:
        raise SignalFileError(path, f"cannot read estimates: {exc.problem}", exc.fix) from None
    layout = f"{dim} position + {n_parameters} estimate columns"
    if table.values.shape[0] == 0:
        where = f"a header row (line {table.header_line}) but no rows of numbers" if table.names else "no rows"
        raise SignalFileError(
            path, f"no estimates in the file: it has {where}", f"write one row of {layout} per estimate"
        )
    n_columns = table.values.shape[1]
    if n_columns != dim + n_parameters:
        what = "the header row names" if table.names else "the rows have"
        raise SignalFileError(
            path,
            f"expected {layout}, but {what} {n_columns} column(s)",
            "one column per position coordinate (m), then one per parameter",
        )
    return table.values[:, :dim], table.values[:, dim:]


def read_estimates(path: str | Path, dim: int, n_parameters: int) -> tuple[Array, Array]:
    """Positions (n, dim) in m and estimates (n, n_parameters) from a file.

    Raises
    ------
    SignalFileError
        (a ValueError) Unsupported format, unreadable, truncated, damaged or too large file,
        values that are not real numbers, a non-numeric CSV cell (naming line, row and
        column), wrong shapes, no estimates, NaN or inf.
    ValueError
        The file does not exist.
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p} does not exist or is not a file")
    suffix = p.suffix.lower()
    if suffix == ".npz":
        positions, estimates = _from_npz(p)
        positions = positions.reshape(-1, dim) if positions.ndim == 1 and dim == 1 else positions
    elif suffix == ".csv":
        positions, estimates = _from_csv(p, dim, n_parameters)
    else:
        raise SignalFileError(p, f"unsupported format {p.suffix or '(no suffix)'!r}", "use .npz or .csv")
    if positions.ndim != 2 or positions.shape[1] != dim:
        raise SignalFileError(p, f"positions must have shape (n, {dim}), got {positions.shape}")
    if estimates.ndim != 2 or estimates.shape != (positions.shape[0], n_parameters):
        raise SignalFileError(
            p, f"estimates must have shape ({positions.shape[0]}, {n_parameters}), got {estimates.shape}"
        )
    if positions.shape[0] == 0:
        raise SignalFileError(p, "no estimates in the file")
    finite = np.isfinite(positions).all(axis=1) & np.isfinite(estimates).all(axis=1)
    if not finite.all():
        rows = ", ".join(str(i + 1) for i in np.flatnonzero(~finite)[:8]) + (" …" if (~finite).sum() > 8 else "")
        raise SignalFileError(p, f"NaN or infinite values in estimate row(s) {rows}", "remove or repair those rows")
    return positions, estimates
