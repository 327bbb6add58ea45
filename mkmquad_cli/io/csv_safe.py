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
