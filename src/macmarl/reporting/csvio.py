"""The one CSV reader of the reporting code: named columns in, NumPy arrays out, clear errors.

Every CSV the report reads (a run's ``metrics.csv``, the paper's curves and final returns)
goes through :func:`read_columns`. Errors name the file, the line and the column.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

import numpy as np


@dataclass
class ColumnTable:
    """The requested columns of one CSV file; ``numeric`` as float64, ``text`` as str arrays."""

    path: Path
    numeric: dict[str, np.ndarray]
    text: dict[str, np.ndarray]
    dropped_partial_last_line: bool = False
    header: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        for columns in (self.numeric, self.text):
            for values in columns.values():
                return len(values)
        return 0


def _parse_float(value: str, path: Path, line: int, column: str, allow_missing: bool) -> float:
    stripped = value.strip()
    if stripped == "" and allow_missing:
        return float("nan")
    try:
        number = float(stripped)
    except ValueError:
        raise ValueError(
            f"{path}: line {line}: column {column!r} holds {value!r}, which is not a number"
        ) from None
    if not allow_missing and not np.isfinite(number):
        raise ValueError(f"{path}: line {line}: column {column!r} must be a finite number, got {value!r}")
    return number


def read_columns(
    path: str | Path,
    *,
    required_numeric: Iterable[str] = (),
    required_text: Iterable[str] = (),
    optional_numeric: str | Iterable[str] = (),
    tolerate_partial_last_line: bool = False,
) -> ColumnTable:
    """Read ``path`` as a CSV with a header row and return the named columns.

    ``required_numeric`` columns must exist and hold finite numbers on every row.
    ``optional_numeric`` columns are kept when present; empty cells there become NaN.
    Pass ``optional_numeric="*"`` to keep every further column that parses as numbers.
    With ``tolerate_partial_last_line`` a last line that was cut off mid-write (no trailing
    newline and too few fields, as a hard-killed writer leaves it) is dropped, not an error.
    """
    path = Path(path)
    required_numeric = list(required_numeric)
    required_text = list(required_text)
    try:
        raw = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such file") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a UTF-8 text CSV file ({exc.reason})") from None
    lines = raw.splitlines(keepends=True)
    rows = list(csv.reader(lines))
    if not rows or not any(cell.strip() for cell in rows[0]):
        raise ValueError(f"{path}: empty CSV file (no header row)")
    header = [name.strip() for name in rows[0]]
    duplicates = sorted({name for name in header if header.count(name) > 1})
    if duplicates:
        raise ValueError(f"{path}: duplicate column names in the header: {', '.join(duplicates)}")
    missing = [name for name in required_numeric + required_text if name not in header]
    if missing:
        raise ValueError(
            f"{path}: missing required column(s) {', '.join(repr(m) for m in missing)}; "
            f"the header has {', '.join(header)}"
        )

    body = rows[1:]
    dropped = False
    if (
        tolerate_partial_last_line
        and body
        and len(body[-1]) < len(header)
        and not lines[-1].endswith(("\n", "\r"))
    ):
        body = body[:-1]
        dropped = True

    index = {name: i for i, name in enumerate(header)}
    kept: list[tuple[int, list[str]]] = []  # (line number, fields)
    for offset, row in enumerate(body):
        line = offset + 2
        if not row or all(not cell.strip() for cell in row):
            continue  # blank line
        if len(row) != len(header):
            raise ValueError(f"{path}: line {line}: expected {len(header)} fields, found {len(row)}")
        kept.append((line, row))

    text: dict[str, np.ndarray] = {}
    for name in required_text:
        cells = [row[index[name]].strip() for _, row in kept]
        for (line, _), cell in zip(kept, cells):
            if cell == "":
                raise ValueError(f"{path}: line {line}: column {name!r} is empty")
        text[name] = np.array(cells, dtype=object)

    def numbers(name: str, allow_missing: bool) -> np.ndarray:
        column = index[name]
        return np.array(
            [_parse_float(row[column], path, line, name, allow_missing) for line, row in kept],
            dtype=np.float64,
        )

    numeric = {name: numbers(name, allow_missing=False) for name in required_numeric}
    if optional_numeric == "*":
        for name in header:
            if name in numeric or name in text:
                continue
            try:
                numeric[name] = numbers(name, allow_missing=True)
            except ValueError:
                pass  # with "*", a free-form text column (a note, a tag) is simply not kept
    else:
        for name in optional_numeric:
            if name in index and name not in numeric:
                numeric[name] = numbers(name, allow_missing=True)
    return ColumnTable(
        path=path,
        numeric=numeric,
        text=text,
        dropped_partial_last_line=dropped,
        header=header,
    )
