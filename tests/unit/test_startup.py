"""The CLI starts at once: importing it, `mkmquad --help` and `mkmquad info file.bvh` load
nothing heavy beyond what ``import numpy, pandas`` loads itself (checked by sys.modules in a
fresh process; the time ratio is benchmarks/bench_startup.py's, never asserted here)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from testdata import DOG_SAMPLE

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("scipy", "matplotlib", "cv2", "dask", "distributed", "tables", "h5py", "numexpr", "PIL",
         "pyarrow")

_PROBE = """
import json, runpy, sys
sys.path.insert(0, sys.argv[1])
import numpy, pandas
base = set(sys.modules)
if sys.argv[2] == "import":
    import mkmquad_cli.cli.app
else:
    sys.argv = ["mkmquad", *sys.argv[2:]]
    try:
        runpy.run_module("mkmquad_cli", run_name="__main__")
    except SystemExit as e:
        assert not e.code, e.code
print(json.dumps(sorted(set(sys.modules) - base)))
"""


def loaded(*args: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", _PROBE, str(ROOT), *args], capture_output=True,
                         text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def heavy_in(modules: list[str]) -> list[str]:
    return [m for m in modules if m.split(".")[0] in HEAVY]


@pytest.mark.parametrize("args", [("import",), ("--help",)], ids=["import the app", "--help"])
def test_cli_loads_no_heavy_library(args):
    assert heavy_in(loaded(*args)) == []


def test_info_on_a_bvh_loads_only_the_csv_reader():
    """`info` reads the file (pyarrow.csv, the BVH value reader) and nothing else heavy."""
    assert [m for m in heavy_in(loaded("info", str(DOG_SAMPLE))) if not m.startswith("pyarrow")] == []
