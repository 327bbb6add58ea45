"""The CLI starts at once: importing it, `mkmquad --help` and `mkmquad info file.bvh` load
nothing heavy beyond what ``import numpy, pandas`` loads itself, and `info` on a BVH and
`--help` load neither pandas nor pydantic (typer's value conversion) nor rich at all, nor
`info` the other commands' modules (checked by sys.modules in a fresh process; the time ratio
is benchmarks/bench_startup.py's, never asserted here)."""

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
if sys.argv.pop(2) == "floor":
    import numpy, pandas
base = set(sys.modules)
if sys.argv[2] == "import":
    import mkmquad_cli.cli.app
else:
    import mkmquad_cli.cli.guard as guard  # the command imports it too
    guard._leave = sys.exit  # the waiting parent raises SystemExit (not os._exit): we print
    sys.argv = ["mkmquad", *sys.argv[2:]]
    try:
        runpy.run_module("mkmquad_cli", run_name="__main__")
    except SystemExit as e:
        assert not e.code, e.code
print(json.dumps(sorted(set(sys.modules) - base)))
"""


def loaded(*args: str, floor: bool = True) -> list[str]:
    """Modules a fresh process imports for ``args``, beyond ``import numpy, pandas`` (floor) or
    beyond the interpreter's own start."""
    out = subprocess.run([sys.executable, "-c", _PROBE, str(ROOT), "floor" if floor else "bare",
                          *args], capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def heavy_in(modules: list[str]) -> list[str]:
    return [m for m in modules if m.split(".")[0] in HEAVY]


@pytest.mark.parametrize("args", [("import",), ("--help",)], ids=["import the app", "--help"])
def test_cli_loads_no_heavy_library(args):
    assert heavy_in(loaded(*args)) == []


def test_info_on_a_bvh_loads_only_the_csv_reader():
    """`info` reads the file (pyarrow.csv, the BVH value reader) and nothing else heavy."""
    assert [m for m in heavy_in(loaded("info", str(DOG_SAMPLE))) if not m.startswith("pyarrow")] == []


#: What `info` on a BVH and `--help` never need: pandas (a BVH is read by Arrow's CSV reader
#: into numpy; ~0.8 s of CPU), pydantic (typer's conversion, replaced by cli/coerce.py), rich.
NEVER_ON_START = ("pandas", "pydantic", "pydantic_core", "rich", "scipy", "matplotlib")


@pytest.mark.parametrize("args", [("info", str(DOG_SAMPLE)), ("--help",), ("info", "--help")],
                         ids=["info a BVH", "--help", "info --help"])
def test_info_and_help_load_no_pandas_no_pydantic(args):
    mods = loaded(*args, floor=False)
    assert "numpy" in mods and "typer" in mods  # the probe sees the imports
    assert [m for m in mods if m.split(".")[0] in NEVER_ON_START] == []
    if args[-1] != "--help":  # each command's module is imported when it runs (cli/lazy.py)
        assert [m for m in mods if m.startswith("mkmquad_cli.cli.") and m.endswith("_cmd")] == []
