"""What every command shares: error reporting and JSON output (the option sets: `options`)."""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Callable
from functools import wraps

import typer
from typer.core import TyperGroup

try:  # typer >= 0.2x carries its own copy of click
    from typer._click.exceptions import ClickException, UsageError
except ImportError:  # pragma: no cover - older typer on the real click
    from click import ClickException, UsageError

from ..core.errors import MkmquadError
from ..io.atomic import set_writer
from ..io.jsonutil import dumps
from .outputs import check_outputs, with_force


class OneLineErrors(TyperGroup):
    """The command group, with click's usage errors (a bad option value, a missing argument) in
    the toolkit's one error style: ``mkmquad: error: ...`` on one line, exit 2."""

    def main(self, *args, standalone_mode: bool = True, **kwargs):
        try:
            rv = super().main(*args, standalone_mode=False, **kwargs)
        except UsageError as e:
            if not standalone_mode:
                raise
            if type(e).__name__ == "NoArgsIsHelpError":  # `mkmquad` alone: the help
                e.show()
                sys.exit(2)
            where = f" (see: {e.ctx.command_path} --help)" if e.ctx is not None else ""
            message = e.format_message().replace("Value error, ", "")
            typer.echo(f"mkmquad: error: {message[:1].lower()}{message[1:]}{where}", err=True)
            sys.exit(2)
        except ClickException as e:
            if not standalone_mode:
                raise
            typer.echo(f"mkmquad: error: {e.format_message()}", err=True)
            sys.exit(e.exit_code)
        except typer.Abort:
            if not standalone_mode:
                raise
            typer.echo("mkmquad: aborted", err=True)
            sys.exit(1)
        if not standalone_mode:
            return rv
        sys.exit(rv if isinstance(rv, int) else 0)


def freeze_imports() -> None:
    """Put every object alive now (the imported modules': they live as long as the process)
    out of the garbage collector's sight (`gc.freeze`): each full collection walks every
    tracked object, and with matplotlib imported analyze's two cost ~0.1-0.15 s of CPU for
    nothing to free. Objects made later are collected as before. Only in the command's own
    process (`guard.one_shot`): in a test or a notebook, a frozen cycle would never be freed."""
    import gc

    from . import guard

    if guard.one_shot:
        gc.freeze()


def announce(points) -> dict:
    """Each warning a reading left (a default taken, an option the data contradict:
    docs/conventions.md) on stderr, loudly; returns what a JSON report carries of it."""
    if points is None:
        return {}
    from pathlib import Path

    for w in points.meta.get("warnings", []):
        typer.echo(f"mkmquad: warning: {Path(points.source).name}: {w}", err=True)
    return {"fps_assumed": bool(points.meta.get("fps_assumed")),
            "assumptions": points.meta.get("assumptions")}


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
            if writes:
                force = kwargs.pop("force", False)
                check_outputs(fn.__name__, kwargs, force)
                set_writer(fn.__name__)
            return fn(*args, **kwargs)
        except (typer.Exit, typer.Abort, KeyboardInterrupt):
            raise
        except BrokenPipeError:  # `| head` closed our output: end quietly, as a shell expects
            from .habits import CLOSED_PIPE_EXIT, silence_stdout

            silence_stdout()
            raise typer.Exit(CLOSED_PIPE_EXIT) from None
        except MkmquadError as e:
            fail(str(e))
        except UsageError as e:  # a bad value found in the command
            fail(e.format_message(), code=2)
        except OSError as e:
            where = f"{e.filename}: " if getattr(e, "filename", None) else ""
            fail(f"{where}{e.strerror or e}")
        except Exception as e:  # never a traceback for users; a bug report line instead
            if os.environ.get("MKMQUAD_DEBUG"):
                traceback.print_exc()
            fail(f"internal error ({type(e).__name__}: {e}); rerun with MKMQUAD_DEBUG=1 and "
                 "report it", code=3)

    writes = with_force(fn, wrapper)  # a command that writes files takes --force
    return wrapper
