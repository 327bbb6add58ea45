"""Names from data are data: cleaned at ingest, escaped in every output.

A body-part name, a joint name or a file name comes from a file nobody vetted. At ingest its
control and format characters (newlines, escape sequences, bidirectional overrides, zero-width
characters) are removed (`clean_name`), so that it cannot break a line of a table, a terminal or a
report. On output it is escaped for the language it lands in: Markdown (`md_escape`), HTML
(``html.escape``; `escape` picks either), matplotlib text, where ``$`` starts mathematics
(`mpl_escape`); CSV and JSON writers quote on their own.
"""

from __future__ import annotations

import html
import re
import unicodedata

#: Unicode categories removed from names: controls, format characters (bidi overrides,
#: zero-width), surrogates, private use, line and paragraph separators.
_DROP = frozenset({"Cc", "Cf", "Cs", "Co", "Zl", "Zp"})
_MD_SPECIAL = re.compile(r"([\\`*_{}\[\]()<>#+\-.!|~$&])")


def clean_name(text) -> str:
    """``text`` as a one-line name: control and format characters removed, ends stripped."""
    text = str(text)
    if text.isprintable():
        return text.strip()
    return "".join(c for c in text if unicodedata.category(c) not in _DROP).strip()


def md_escape(text) -> str:
    """Literal text inside Markdown: every character Markdown could read as syntax escaped
    with a backslash (so ``![x](/etc/passwd)`` stays text), after `clean_name`."""
    return _MD_SPECIAL.sub(r"\\\1", clean_name(text))


def md_unescape(text: str) -> str:
    return re.sub(r"\\(.)", r"\1", text)


def mpl_escape(text) -> str:
    """Literal text for a matplotlib label: ``$`` would start mathtext (and a bad formula
    raises while the figure is drawn)."""
    return clean_name(text).replace("$", r"\$")


def escape(text, markup: str = "html") -> str:
    """``text`` (any value; None is empty) as literal text in ``markup``: "html" (element text and
    quoted attribute values) or "md" (`md_escape`), after `clean_name`'s removal of control
    and format characters (newlines inside a value become nothing)."""
    s = "" if text is None else str(text)
    if markup == "html":
        return html.escape(clean_name(s), quote=True)
    if markup == "md":
        return md_escape(s)
    raise ValueError(f"unknown markup {markup!r}")
