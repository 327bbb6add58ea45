"""What every command shares: input options, error reporting, JSON output."""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Annotated

import click
import typer

from ..core.errors import MkmquadError
from ..core.limbs import LimbMap
from ..core.source import Source
from ..detect.limb_map import find_limb_map
from ..io.jsonutil import dumps
from ..io.limb_file import parse_limb_options, read_limb_file
from ..io.registry import FORMATS
from ..io.tracks import DEFAULT_MIN_LIKELIHOOD, TrackOptions
from ..pipelines.load import load

# ---- options shared by every command that reads a motion or track file
InputFile = Annotated[Path, typer.Argument(help="BVH, DeepLabCut .csv/.h5, SLEAP .slp, .c3d, or "
                                           "a marker table (.csv/.tsv/.txt).", show_default=False)]
FpsOpt = Annotated[float | None, typer.Option("--fps", help="Frame rate, for tables that do not "
                                              "carry one (DLC files take it from the video "
                                              "beside them when there is one).")]
UnitsOpt = Annotated[str | None, typer.Option("--units", help="Length unit of a table: m, cm, mm, "
                                              "px. BVH units are guessed from the body size.")]
UpOpt = Annotated[str | None, typer.Option("--up", help="Up axis: x, y, z, or -y (image rows grow "
                                           "downwards). Default: y for BVH, z for 3-D tables, -y "
                                           "for 2-D tracks.")]
ColumnsOpt = Annotated[str | None, typer.Option("--columns", help="Point names of a table without "
                                                "a header, comma-separated, in column order "
                                                "(e.g. Head,Withers,Sacrum,FL,FR,HL,HR).")]
DimsOpt = Annotated[int | None, typer.Option("--dims", help="Coordinates per point in a table "
                                             "without a header (default 3).", min=2, max=3)]
LikelihoodOpt = Annotated[float, typer.Option("--min-likelihood", help="Tracked samples under this "
                                              "confidence are treated as missing.", min=0.0,
                                              max=1.0)]
FormatOpt = Annotated[str | None, typer.Option("--format", help=f"Force the input format: "
                                               f"{', '.join(FORMATS)}.")]
LimbOpt = Annotated[list[str] | None, typer.Option("--limb", help="Name a limb's extremity (or "
                                                   "override the automatic mapping): LF=LeftHand_end."
                                                   " Repeat for each limb.")]
LimbFileOpt = Annotated[Path | None, typer.Option("--limbs", help="TOML limb mapping file "
                                                  "([limbs] LF = \"LeftHand_end\" ...).")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON instead of text.")]


CalibrateOpt = Annotated[str | None, typer.Option("--calibrate", help="2-D tracks: pixels to "
                                                  "metres from a known length in the image, "
                                                  "X1,Y1,X2,Y2,METRES (two points and their "
                                                  "distance).")]


def track_options(fps=None, units=None, up=None, columns=None, dims=None,
                  min_likelihood=DEFAULT_MIN_LIKELIHOOD, calibrate=None) -> TrackOptions:
    cols = tuple(c.strip() for c in columns.split(",") if c.strip()) if columns else None
    if up is not None and up not in ("x", "y", "z", "-y"):
        raise typer.BadParameter("--up must be x, y, z or -y")
    cal = None
    if calibrate:
        try:
            cal = tuple(float(v) for v in calibrate.split(","))
        except ValueError:
            raise typer.BadParameter("--calibrate expects X1,Y1,X2,Y2,METRES") from None
        if len(cal) != 5:
            raise typer.BadParameter("--calibrate expects X1,Y1,X2,Y2,METRES")
    return TrackOptions(fps=fps, units=units, up_axis=up, columns=cols, dims=dims,
                        min_likelihood=min_likelihood, calibration=cal)


def load_input(path: Path, options: TrackOptions, fmt: str | None) -> Source:
    if not path.exists():
        raise MkmquadError("no such file", path)
    if path.is_dir():
        raise MkmquadError("is a folder, not a file", path)
    return load(path, options, fmt)


def limb_map_for(source: Source, limb: list[str] | None, limb_file: Path | None) -> LimbMap:
    explicit: dict = {}
    method = "option"
    if limb_file is not None:
        explicit.update(read_limb_file(limb_file))
        method = "file"
    if limb:
        explicit.update(parse_limb_options(limb))
    return find_limb_map(source.points, explicit or None, method=method)


def print_json(obj) -> None:
    sys.stdout.write(dumps(obj))
    sys.stdout.write("\n")


def fail(message: str, code: int = 1):
    typer.echo(f"mkmquad: error: {message}", err=True)
    raise typer.Exit(code)


def handle_errors(fn: Callable) -> Callable:
    """Library errors become one line on stderr and exit 1; anything else is an internal error,
    shown with its traceback only when MKMQUAD_DEBUG is set."""

    @wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except (typer.Exit, typer.Abort, KeyboardInterrupt):
            raise
        except MkmquadError as e:
            fail(str(e))
        except (typer.BadParameter, click.UsageError) as e:  # a bad value found in the command
            fail(e.format_message(), code=2)
        except OSError as e:
            where = f"{e.filename}: " if getattr(e, "filename", None) else ""
            fail(f"{where}{e.strerror or e}")
        except Exception as e:  # never a traceback for users; a bug report line instead
            if os.environ.get("MKMQUAD_DEBUG"):
                traceback.print_exc()
            fail(f"internal error ({type(e).__name__}: {e}); rerun with MKMQUAD_DEBUG=1 and "
                 "report it", code=3)

    return wrapper
