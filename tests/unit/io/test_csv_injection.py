"""Issue 18: names from data written into CSV cells are never formulas to a spreadsheet
(OWASP's CSV-injection advice: a text cell starting with = + - @, tab or CR gets a leading
quote; numbers stay numbers). Judged from the written bytes with Python's csv module."""

from __future__ import annotations

import csv

import numpy as np
import pandas as pd

from mkmquad_cli.core.points import Points
from mkmquad_cli.io.csv_safe import csv_text, safe_frame, unescape
from mkmquad_cli.io.points_table import write_points
from mkmquad_cli.io.support_table import write_support_table
from mkmquad_cli.io.tracks import read_marker_table

EVIL = ("=HYPERLINK(\"http://x.invalid/?\"&A1)", "+1+1", "-2+3", "@SUM(A1:A9)",
        "=cmd|' /C calc'!A0")


def _is_number(cell: str) -> bool:
    try:
        float(cell)
        return True
    except ValueError:
        return False


def _cells(path):
    with open(path, newline="") as f:
        return [c for row in csv.reader(f) for c in row]


def _assert_no_formula(cells):
    bad = [c for c in cells if c[:1] in ("=", "+", "-", "@", "\t", "\r") and not _is_number(c)]
    assert not bad, bad[:5]


def test_the_rule_on_single_cells():
    assert csv_text("=1+1") == "'=1+1" and csv_text("@x") == "'@x"
    assert csv_text("\tx") == "'\tx" and csv_text("\rx") == "'\rx"
    assert csv_text("-2+3") == "'-2+3" and csv_text("+A1") == "'+A1"
    for same in ("-1.5", "+3e-2", "-7", "LF", "", "a=b", 1.5, -2, None):
        assert csv_text(same) == same
    assert unescape(csv_text("=x")) == "=x" and unescape("'plain") == "'plain"
    df = pd.DataFrame({"=a": ["=b", "ok"], "n": [-1.0, 2.0], "mixed": [-3, "-x"]})
    out = safe_frame(df)
    assert list(out.columns) == ["'=a", "n", "mixed"]
    assert list(out["'=a"]) == ["'=b", "ok"]
    assert out["n"].tolist() == [-1.0, 2.0] and out["mixed"].tolist() == [-3, "'-x"]
    assert list(df.columns) == ["=a", "n", "mixed"]  # the caller's frame is not changed


def test_a_points_table_with_formula_names_is_safe_and_reads_back(tmp_path):
    pos = np.arange(5 * len(EVIL) * 2, dtype=float).reshape(5, len(EVIL), 2) - 20.0
    pts = Points(names=EVIL, positions=pos, fps=25.0, up_axis="-y", units="px")
    out = tmp_path / "p.csv"
    write_points(pts, out)
    cells = _cells(out)
    _assert_no_formula(cells)
    assert "'=cmd|' /C calc'!A0_x" in cells and "-20.0" in cells  # numbers stay numbers
    back = read_marker_table(out)
    assert back.names == EVIL
    assert np.array_equal(back.positions, pos)


def test_a_support_table_names_an_evil_individual_as_text(tmp_path):
    out = tmp_path / "s.csv"
    write_support_table({"LF": [(0, 5)], "RH": [(2, 9)]}, 10.0, out, individual="@evil")
    cells = _cells(out)
    _assert_no_formula(cells)
    assert cells.count("'@evil") == 2


def test_batch_tables_escape_names_from_data(tmp_path):
    """A multi-animal file whose individuals are formulas: the batch table's individual column
    is text."""
    from test_individuals import _two_horses

    from mkmquad_cli.pipelines.batch import BatchOptions, run_batch
    from mkmquad_cli.pipelines.load import InputOptions

    path = _two_horses(tmp_path)
    lines = path.read_text().split("\n")
    assert lines[1].startswith("individuals,a,")
    lines[1] = lines[1].replace(",a", ",=1+1").replace(",b", ",@SUM(A1)")
    path.write_text("\n".join(lines))
    out = tmp_path / "b.csv"
    run_batch([path], BatchOptions(task="detect", inputs=InputOptions(fps=15.0),
                                   each_individual=True), out, workers=1)
    cells = _cells(out)
    _assert_no_formula(cells)
    assert {"'=1+1", "'@SUM(A1)"} <= set(cells)
