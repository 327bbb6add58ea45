"""Issue 28: the tables analyze writes (supports.csv, strides.csv, joint_angles.csv) come from
`csv_safe.write_rows`, without pandas, and are the bytes pandas' ``to_csv`` writes from the same
rows: checked against pandas itself on random columns (ints, floats, blanks, flags, text with
the CSV's own special characters and spreadsheet triggers) and on the real tables of the
sample and a shared dog clip; and `analyze` in a fresh process no longer imports pandas."""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from testdata import DOG_SAMPLE, shared_file

from mkmquad_cli.detect.limb_map import find_limb_map
from mkmquad_cli.gait.angles import CURVE_COLUMNS, bout_angle_curves, curves_frame, curves_rows
from mkmquad_cli.io.csv_safe import to_csv, write_rows
from mkmquad_cli.io.stride_table import FLOAT_FORMAT, stride_frame, write_stride_table
from mkmquad_cli.io.support_table import support_frame, write_support_table
from mkmquad_cli.io.tracks import TrackOptions
from mkmquad_cli.pipelines.classify import classify_detection
from mkmquad_cli.pipelines.detect import run_detect
from mkmquad_cli.pipelines.load import load

ROOT = Path(__file__).resolve().parents[3]

TEXT = st.text(alphabet=st.sampled_from(list("ab,\"'\n=+-@ 1.5e")), max_size=6)
CELLS = {
    "int": st.integers(-10**6, 10**6),
    "float": st.floats(allow_nan=True, allow_infinity=True, width=64),
    "blank": st.none(),
    "flag": st.booleans(),
    "text": TEXT,
}


@st.composite
def tables(draw):
    """Columns each drawn from one or two cell kinds (a column of ints with blanks is a float
    column to pandas; text with numbers an object column)."""
    n_cols = draw(st.integers(1, 5))
    n_rows = draw(st.integers(0, 6))
    kinds = [draw(st.lists(st.sampled_from(sorted(CELLS)), min_size=1, max_size=2, unique=True))
             for _ in range(n_cols)]
    cols = [[draw(st.one_of(*(CELLS[k] for k in ks))) for _ in range(n_rows)] for ks in kinds]
    names = [draw(TEXT) + str(i) for i in range(n_cols)]
    return names, list(zip(*cols, strict=True)) if n_rows else []


def _pandas_bytes(names, rows, float_format):
    f = io.StringIO()
    to_csv(pd.DataFrame(rows, columns=names), f, float_format=float_format)
    return f.getvalue()


def _ours(names, rows, float_format):
    f = io.StringIO()
    write_rows(f, names, rows, float_format=float_format)
    return f.getvalue()


@settings(max_examples=150, deadline=None)
@given(tables(), st.sampled_from([None, FLOAT_FORMAT, "%.3f"]))
def test_rows_are_written_as_pandas_writes_them(table, float_format):
    names, rows = table
    assert _ours(names, rows, float_format) == _pandas_bytes(names, rows, float_format)


def test_pandas_quirks_by_hand():
    """What the rule follows, each case written out: ints with a blank read as floats (12.0, or
    by the format: 12), a flag with a blank is text, a formula-like cell gets its quote."""
    rows = [(12, True, "=x", 0.1, float("nan")), (None, None, "-1.5", 2.0, None)]
    names = ["i", "flag", "t", "f", "empty"]
    assert _ours(names, rows, None) == "i,flag,t,f,empty\n12.0,True,'=x,0.1,\n,,-1.5,2.0,\n"
    assert _ours(names, rows, "%.10g") == "i,flag,t,f,empty\n12,True,'=x,0.1,\n,,-1.5,2,\n"
    assert _ours(["a"], [(None,)], None) == 'a\n""\n'  # a lone blank cell is quoted (csv)


def _analysed(path):
    src = load(path, TrackOptions(), None)
    lm = find_limb_map(src.points)
    det = run_detect(src, lm)
    return src, lm, det, classify_detection(det)


@pytest.mark.parametrize("name", ["sample", "D1_010"])
def test_the_real_tables_are_pandas_bytes(tmp_path, name):
    path = DOG_SAMPLE if name == "sample" else shared_file("dog_mann/D1_010_KAN01_001.bvh")
    src, lm, det, ga = _analysed(path)
    sup = det.support
    stance = {k: v.stance for k, v in sup.limbs.items()}
    write_support_table(stance, sup.fps, tmp_path / "s.csv", "rex", events=sup.events())
    df = support_frame(stance, sup.fps, sup.events())
    df.insert(0, "individual", "rex")
    f = io.StringIO()
    to_csv(df, f)
    assert (tmp_path / "s.csv").read_text() == f.getvalue()
    write_stride_table(ga, tmp_path / "t.csv", units=src.points.units)
    f = io.StringIO()
    to_csv(stride_frame(ga), f, float_format=FLOAT_FORMAT)
    assert (tmp_path / "t.csv").read_text() == f.getvalue()
    assert len(ga.strides) >= 5 and f.getvalue().count("\n") == len(ga.strides) + 1
    curves = bout_angle_curves(src.points, lm, ga)
    rows = curves_rows(curves)
    assert len(rows) > 1000 and math.isfinite(rows[0][5])
    f = io.StringIO()
    to_csv(curves_frame(curves), f)
    assert _ours(CURVE_COLUMNS, rows, None) == f.getvalue()


@pytest.mark.slow
def test_analyze_imports_no_pandas_nor_pyplot(tmp_path):
    """The whole command in one process (no fork): its modules afterwards. Its figures are
    matplotlib Figures of its own (plot.common.figure): pyplot is not imported either."""
    probe = ("import json, runpy, sys\n"
             "sys.argv = ['mkmquad', 'analyze', sys.argv[1], '-o', sys.argv[2]]\n"
             "try:\n    runpy.run_module('mkmquad_cli', run_name='__main__')\n"
             "except SystemExit as e:\n    assert not e.code, e.code\n"
             "print(json.dumps(sorted(sys.modules)))\n")
    env = dict(os.environ, MKMQUAD_NO_FORK="1", PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", probe, str(DOG_SAMPLE), str(tmp_path / "a")],
                         capture_output=True, text=True, check=True, env=env).stdout
    mods = json.loads(out.strip().splitlines()[-1])
    assert "matplotlib" in mods and "mkmquad_cli.pipelines.analyze" in mods
    assert [m for m in mods if m.split(".")[0] in ("pandas", "pyarrow")] == []
    assert "matplotlib.pyplot" not in mods and "matplotlib.figure" in mods
    assert (tmp_path / "a" / "strides.csv").stat().st_size > 0
    assert np.loadtxt(tmp_path / "a" / "joint_angles.csv", delimiter=",", skiprows=1,
                      usecols=(4, 5, 6)).shape[1] == 3
