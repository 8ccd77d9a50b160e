"""UTF-8 ``.csv`` files: ``#`` lines, an optional row of column names, then one row of numbers per sample.

One reader for every CSV gpff takes: signal files (:func:`load_csv_fields`: ``# key: value``
header lines and a header row naming the columns) and tables of numbers such as appended
estimates (:func:`read_csv_table`: ``#`` comment lines and an optional header row). Both

- read UTF-8 with or without a byte-order mark, LF, CRLF or CR line ends;
- refuse a file larger than :data:`~gpff.signals_io.MAX_FILE_BYTES`, and one whose last line
  has no line break (a cut inside the last number would leave a shorter number that parses);
- accept only plain decimal numbers (``.`` decimal point, optional exponent, ``nan``/``inf``
  left to the finiteness checks), with spaces around them; ``1_000``, ``0x10``, non-ASCII
  digits and ``1,5`` meant as 1.5 are refused, naming the line, the row and the column.
"""

from __future__ import annotations

import csv
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gpff.signals_io.datatypes import MAX_FILE_BYTES, Array, Field, SignalFileError
from gpff.signals_io.fields import SignalFields, check_file_size, signal_columns

_NUMBER = r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|nan|inf|infinity)"
_NUMBER_CELL = re.compile(rf"[ \t]*{_NUMBER}[ \t]*", re.IGNORECASE)
_NUMBER_ROW = re.compile(rf"[ \t]*{_NUMBER}[ \t]*(?:,[ \t]*{_NUMBER}[ \t]*)*", re.IGNORECASE)
_SEPARATORS = "use ',' between cells and '.' as decimal point"
_SEPARATOR_HINT = f"{_SEPARATORS} (a truncated file?)"


def is_number(cell: str) -> bool:
    """Whether a CSV cell is a plain decimal number (``nan`` and ``inf`` included), spaces around allowed."""
    return _NUMBER_CELL.fullmatch(cell) is not None


def is_column_name(cell: str) -> bool:
    """Whether a CSV cell is a column name: not a number, and starting with a letter or ``_``."""
    name = cell.strip()
    return bool(name) and (name[0].isalpha() or name[0] == "_") and not is_number(name)


# --------------------------------------------------------------------------- writing


def _csv_value(value: Field) -> str:
    if isinstance(value, str):
        return value
    arr = np.asarray(value)
    if arr.ndim == 0:
        return repr(arr.item())
    return ", ".join(repr(x) for x in arr.tolist())


def encode_csv(header: Mapping[str, Field], signals: Mapping[str, tuple[Array, Sequence[str] | None]]) -> bytes:
    """Bytes of a signal CSV: ``# key: value`` lines for ``header``, then the (N,)/(N, n) ``signals`` as columns."""
    lines = [f"# {key}: {_csv_value(value)}" for key, value in header.items()]
    names: list[str] = []
    columns: list[Array] = []
    for key, (arr, axes) in signals.items():
        names.extend(signal_columns(key, arr.shape, axes))
        columns.append(arr.reshape(arr.shape[0], -1))
    lines.append(",".join(names))
    table = np.hstack(columns)
    # repr gives the shortest string that round-trips exactly and that MATLAB parses
    lines.extend(",".join(map(repr, row)) for row in table.tolist())
    return ("\n".join(lines) + "\n").encode("utf-8")


# --------------------------------------------------------------------------- reading


@dataclass(frozen=True, eq=False)
class CsvTable:
    """A CSV table of numbers as read by :func:`read_csv_table`.

    Attributes
    ----------
    names : tuple of str or None
        The header row's column names, None if the file has no header row.
    values : numpy.ndarray
        The numbers, shape (n_rows, n_columns), float64 (NaN/inf as written).
    lines : tuple of int
        1-based line number of each row of ``values`` in the file.
    header_line : int or None
        1-based line number of the header row, None if there is none.
    """

    names: tuple[str, ...] | None
    values: Array
    lines: tuple[int, ...]
    header_line: int | None


def read_csv_table(
    path: str | os.PathLike[str], *, max_bytes: int = MAX_FILE_BYTES, max_rows: int | None = None
) -> CsvTable:
    """A table of numbers: ``#`` comment lines, an optional header row, then rows of numbers.

    The first row is taken as a header row only when every one of its cells is a column
    name (:func:`is_column_name`: not a number, starting with a letter or ``_``); otherwise
    it is a row of numbers like the others, so a headerless file keeps every row, and a
    first row with a mistyped number is refused rather than dropped as a header.

    Parameters
    ----------
    path
        The ``.csv`` file.
    max_bytes
        Largest file size, bytes (default :data:`~gpff.signals_io.MAX_FILE_BYTES`).
    max_rows
        Largest number of rows of numbers (counted before any is parsed); None: no such limit.

    Raises
    ------
    SignalFileError
        Not UTF-8, too large (or more than ``max_rows`` rows), truncated (no final line break), rows of different lengths,
        or a cell that is not a number (the message names line, row and column). An
        empty file, or one holding only a header row, gives a table with no rows.
    FileNotFoundError
        The file does not exist.
    """
    path = Path(path)
    body = _body(path, _read_text(path, max_bytes), None)
    if not body:
        return CsvTable(None, np.zeros((0, 0)), (), None)
    first_line, first = body[0]
    cells = _cells(first)
    names: tuple[str, ...] | None = None
    if all(is_column_name(c) for c in cells):
        names = tuple(c.strip() for c in cells)
        body = body[1:]
    hint = (
        ""
        if names
        else f" (if line {first_line} is a header row: every cell of it must be a column name starting with a letter)"
    )
    if max_rows is not None and len(body) > max_rows:
        raise SignalFileError(
            path,
            f"{len(body)} rows, more than the {max_rows} a file of this kind may hold",
            "split it into several files",
        )
    width = len(names) if names else len(cells)
    values = _numbers(path, body, width, names, "the header row" if names else f"line {first_line}", hint, max_bytes)
    return CsvTable(names, values, tuple(n for n, _ in body), first_line if names else None)


def load_csv_fields(path: Path, max_bytes: int = MAX_FILE_BYTES) -> SignalFields:
    """A signal CSV (``# key: value`` header lines, a header row, rows of numbers) as the fields of a signal file."""
    header: dict[str, str] = {}
    late: dict[str, int] = {}
    body = _body(path, _read_text(path, max_bytes), header, late)
    if not body:
        raise SignalFileError(path, "no header row and no data", "the file is empty or truncated: write it again")
    (first_line, first), body = body[0], body[1:]
    names = [c.strip() for c in _cells(first)]
    if len(set(names)) != len(names) or any(not c for c in names):
        raise SignalFileError(
            path,
            f"header row (line {first_line}) has empty or repeated column names: {names}",
            "name every column once",
        )
    if all(is_number(c) for c in names):
        raise SignalFileError(
            path,
            f"line {first_line} holds numbers where the header row naming the columns is expected",
            "add a header row naming the columns, e.g. 'error' (see gpff.signals_io)",
        )
    table = _numbers(path, body, len(names), tuple(names), "the header row", "", max_bytes)
    return SignalFields(path, header, {name: table[:, j] for j, name in enumerate(names)}, late)


def _read_text(path: Path, max_bytes: int) -> str:
    check_file_size(path, max_bytes)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SignalFileError(path, f"not UTF-8 text ({exc})", "save the CSV as UTF-8 (or plain ASCII)") from exc
    _check_complete(path, text)
    return text


def _check_complete(path: Path, text: str) -> None:
    """Refuse a non-empty text whose last line has no line end: the file was cut off.

    A cut inside the last number leaves a shorter number that still parses (and a cut at a
    line end loses whole rows, which the row count catches), so every line must end with a
    newline, as gpff, MATLAB's writematrix/writetable and Python's csv module write them.
    """
    if text and not text.endswith(("\n", "\r")):
        last = text.splitlines()[-1]
        raise SignalFileError(
            path,
            f"the last line ({last[-40:]!r}) does not end with a line break: the file is truncated",
            "copy the file again; if it was written by hand or by your own script, end every line, "
            "the last one too, with a newline",
        )


def _body(
    path: Path, text: str, header: dict[str, str] | None, late: dict[str, int] | None = None
) -> list[tuple[int, str]]:
    """The non-empty, non-``#`` lines with their 1-based numbers.

    ``header`` None: every ``#`` line is a comment. Otherwise the ``# key: value`` lines before
    the first other line are collected into it (a key given twice with two values is refused), and
    those after it into ``late`` (key -> line number), so a reader can say where a missing key is.
    """
    body: list[tuple[int, str]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            key, sep, value = stripped[1:].partition(":")
            key, value = key.strip(), value.strip()
            if header is not None and sep and key and not body:
                if key in header and header[key] != value:
                    raise SignalFileError(
                        path, f"header key {key!r} given twice ({header[key]!r}, {value!r}) ", "keep one"
                    )
                header[key] = value
            elif late is not None and sep and key and body:
                late.setdefault(key, lineno)
            continue
        body.append((lineno, line))
    return body


def _cells(line: str) -> list[str]:
    return next(csv.reader([line])) if '"' in line else line.split(",")


def _numbers(
    path: Path,
    body: list[tuple[int, str]],
    width: int,
    names: Sequence[str] | None,
    widest: str,
    hint: str,
    max_bytes: int,
) -> Array:
    """The rows of ``body`` as a (len(body), width) float table; every cell must be a plain number."""
    if len(body) * width * 8 > max_bytes:
        raise SignalFileError(
            path,
            f"{len(body)} rows of {width} numbers are more than the {max_bytes} bytes a file may hold",
            "split the data into several files",
        )
    rows: list[list[str]] = []
    for row, (lineno, line) in enumerate(body, start=1):
        cells = _cells(line)
        if len(cells) != width:
            raise SignalFileError(
                path, f"line {lineno} has {len(cells)} cells but {widest} has {width} columns", _SEPARATOR_HINT
            )
        if _NUMBER_ROW.fullmatch(line) is None:
            for column, cell in enumerate(cells, start=1):
                if not is_number(cell):
                    name = f" ({names[column - 1]!r})" if names else ""
                    fix = "write every data cell as a plain number with '.' as decimal point, e.g. 1.5e-05"
                    if ";" in line:
                        fix = f"{_SEPARATORS} (line {lineno} has ';')"
                    raise SignalFileError(
                        path,
                        f"line {lineno} (data row {row}), column {column}{name}: {cell!r} is not a number",
                        fix + (hint if row == 1 else ""),
                    )
        rows.append(cells)
    return np.array(rows, dtype=float).reshape(len(rows), width)
