"""CSV cells a spreadsheet will not execute (CSV / formula injection).

Names from data land in CSV cells: body parts and individuals (column headers of a points
table, an ``individual`` column), file names and error messages in a batch's tables. A cell
that starts with ``=``, ``+``, ``-`` or ``@`` (or a tab or carriage return) is read by Excel,
LibreOffice and Google Sheets as a formula, which can run commands (``=cmd|' /C calc'!A0``) or
send data away (``=HYPERLINK(...)``). Following OWASP's CSV-injection advice, every *text* cell
(and header) starting with one of those characters is prefixed with a single quote, which a
spreadsheet shows as text; the CSV writer then quotes the cell where it must and doubles its
quotes. Numbers stay numbers: numeric columns are not touched, nor is a text cell that is
exactly a number (``-1.5``, ``+3e-2``). mkmquad's own table reader removes the quote again
(`unescape`), so a points table written and read back keeps its names.
"""

from __future__ import annotations

import csv
import math
import numbers
import re

#: OWASP's list: the characters that make a spreadsheet read a cell as a formula.
TRIGGERS = ("=", "+", "-", "@", "\t", "\r")
_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?")


def csv_text(value):
    """``value`` safe for a spreadsheet cell: a string starting with a trigger gets a leading
    ``'`` (unless it is exactly a number); anything else is returned as it is."""
    if isinstance(value, str) and value.startswith(TRIGGERS) and not _NUMBER.fullmatch(value):
        return "'" + value
    return value


def unescape(text: str) -> str:
    """The inverse of `csv_text` for one of mkmquad's own cells."""
    if text.startswith("'") and text[1:].startswith(TRIGGERS):
        return text[1:]
    return text


def safe_frame(df):
    """``df`` (a pandas DataFrame) with its headers and text cells passed through `csv_text` (a
    copy when anything changes; numeric columns are never touched)."""
    import pandas as pd  # here: the table reader imports `unescape` at start-up

    columns = [csv_text(c) for c in df.columns]
    text = [c for c in df.columns
            if df[c].dtype == object or isinstance(df[c].dtype, pd.StringDtype)]
    if columns == list(df.columns) and not text:
        return df
    out = df.copy()
    for c in text:
        out[c] = out[c].map(csv_text)
    out.columns = columns
    return out


def to_csv(df, f, **kwargs) -> None:
    """``df.to_csv(f, index=False, **kwargs)`` with `safe_frame`'s cells."""
    safe_frame(df).to_csv(f, index=False, **kwargs)


def _missing(v) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v))


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _column_text(values: list, float_format: str | None) -> list[str]:
    """A column's cells as pandas' ``to_csv`` writes them: a column of numbers with a float or
    a blank among them is a float column (each cell by ``float_format``, else its shortest
    repr: an int there reads 12.0); numbers alone, ints; anything else as text (`csv_text`),
    blank where missing."""
    # the common cases, quickly (the same text as the general rules below)
    if all(type(v) is float for v in values):
        fmt = (lambda v: float_format % v) if float_format else float.__repr__
        return ["" if v != v else fmt(v) for v in values]
    if all(type(v) is int for v in values):
        return [str(v) for v in values]
    if all(type(v) is str for v in values):
        safe = {v: csv_text(v) for v in set(values)}  # a column of a few names, repeated
        return [safe[v] for v in values]
    present = [v for v in values if not _missing(v)]
    if all(_is_number(v) for v in present):
        if len(present) < len(values) or any(not isinstance(v, numbers.Integral)
                                              for v in present):
            fmt = (lambda v: float_format % v) if float_format else (lambda v: repr(float(v)))
            return ["" if _missing(v) else fmt(v) for v in values]
        return [str(int(v)) for v in values]
    return ["" if _missing(v) else csv_text(v) if isinstance(v, str) else str(v)
            for v in values]


def write_rows(f, columns, rows, float_format: str | None = None) -> None:
    """Rows (tuples in the order of ``columns``) as the CSV `to_csv` writes from the same
    table in pandas, byte for byte (its type per column, ``float_format``, blanks, quoting,
    `csv_text`'s cells), without pandas: a command that only writes tables need not import
    it (0.4 s)."""
    cols = list(zip(*rows, strict=True)) if rows else [() for _ in columns]
    text = [_column_text(list(c), float_format) for c in cols]
    w = csv.writer(f, lineterminator="\n")
    w.writerow([csv_text(c) for c in columns])
    w.writerows(zip(*text, strict=True))
