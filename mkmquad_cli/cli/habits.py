"""The shell habits every command keeps: ``--quiet`` / ``--verbose``, progress bars only on a
terminal, ``-`` for standard input and output, a closed pipe ending quietly, no numpy warning on
the terminal.

Exit codes (docs/index.md "Exit codes"): 0 done; 1 bad data, or a file that cannot be read or
written; 2 a usage error (an unknown option, a bad value); 3 an internal error (a bug); 141 the
reader of our output went away (``| head``), as a shell reports a process ended by SIGPIPE.
"""

from __future__ import annotations

import contextlib
import inspect
import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Annotated

import typer

from ..core.errors import MkmquadError

#: -1 quiet, 0 normal, 1 verbose; set by every command's --quiet / --verbose.
LEVEL = {"value": 0}
CLOSED_PIPE_EXIT = 141
STDIN_SUFFIX = {"bvh": ".bvh", "s4d": ".s4d", "dlc-csv": ".csv", "dlc-h5": ".h5", "sleap": ".slp",
                "c3d": ".c3d", "table": ".csv"}


def note(message: str) -> None:
    """An informational line on stderr ("wrote …"), silent with --quiet."""
    if LEVEL["value"] >= 0:
        typer.echo(message, err=True)


def detail(message: str) -> None:
    """A line only --verbose shows (each step as it starts)."""
    if LEVEL["value"] > 0:
        typer.echo(f"mkmquad: {message}", err=True)


class _NoBar:
    current_item = None

    def update(self, n: int = 1) -> None:
        pass


@contextlib.contextmanager
def progress(length: int, label: str):
    """A progress bar on stderr while both standard output and standard error are terminals
    and --quiet is not given; otherwise nothing (no stray label in a pipe or a log). The bar
    names its ``current_item`` (a step's name) when one is set before `update`."""
    if LEVEL["value"] >= 0 and sys.stderr.isatty() and sys.stdout.isatty():
        with typer.progressbar(length=length, label=label, file=sys.stderr, show_eta=False,
                               item_show_func=lambda item: item or "") as bar:
            yield bar
    else:
        yield _NoBar()


@contextlib.contextmanager
def steps(length: int, label: str):
    """A bar over a pipeline's steps: yields the ``progress`` hook to hand the pipeline (called
    with each step's name as it starts: the bar counts the steps finished and names the one
    under way; --verbose also says it on stderr). At the end the bar is full, whatever steps
    were skipped."""
    with progress(length, label) as bar:
        started = [0]  # steps started; the bar counts those finished

        def hook(step: str) -> None:
            bar.current_item = step
            bar.update(1 if 0 < started[0] <= length else 0)
            started[0] += 1
            detail(step)

        yield hook
        bar.current_item = "done"
        bar.update(length - min(max(started[0] - 1, 0), length))


def with_verbosity(fn: Callable) -> Callable:
    """Give a command ``-q/--quiet`` and ``-v/--verbose`` (its own options keep their order)."""
    sig = inspect.signature(fn, eval_str=True)
    added = [
        inspect.Parameter("quiet", inspect.Parameter.KEYWORD_ONLY, default=False, annotation=Annotated[
            bool, typer.Option("-q", "--quiet", help="Print nothing but the results and errors: "
                               "no progress bar, no 'wrote …' lines.")]),
        inspect.Parameter("verbose", inspect.Parameter.KEYWORD_ONLY, default=False, annotation=Annotated[
            bool, typer.Option("-v", "--verbose", help="Say each step as it starts, on stderr.")]),
    ]

    @wraps(fn)
    def command(*args, quiet: bool = False, verbose: bool = False, **kwargs):
        if quiet and verbose:
            raise typer.BadParameter("--quiet and --verbose do not go together")
        LEVEL["value"] = -1 if quiet else (1 if verbose else 0)
        return fn(*args, **kwargs)

    params = list(sig.parameters.values())
    keyword = [p.replace(kind=inspect.Parameter.KEYWORD_ONLY)
               if p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD and p.default is not p.empty
               else p for p in params]
    command.__signature__ = sig.replace(parameters=keyword + added)
    command.__annotations__ = {p.name: p.annotation for p in keyword + added}
    return command


def silence_stdout() -> None:
    """After a closed pipe: point stdout at /dev/null so that the final flush raises nothing."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def is_stream(path) -> bool:
    return path is not None and str(path) == "-"


@contextlib.contextmanager
def stdin_file(fmt: str | None):
    """Standard input spooled to a temporary file of the format's suffix (readers seek and
    sniff); errors name ``<stdin>``, never the temporary file."""
    if not fmt:
        raise typer.BadParameter("reading standard input ('-') needs the input format: --format "
                                 "(analyze: --input-format)")
    tmpdir = tempfile.mkdtemp(prefix="mkmquad-stdin-")
    path = Path(tmpdir) / f"stdin{STDIN_SUFFIX.get(fmt, '')}"
    try:
        with open(path, "wb") as f:
            shutil.copyfileobj(sys.stdin.buffer, f, 1 << 20)
        try:
            yield path
        except MkmquadError as e:
            raise _renamed(e, str(path), "<stdin>") from None
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


def _renamed(e: MkmquadError, old: str, new: str) -> MkmquadError:
    file = new if e.file == old else e.file
    out = type(e).__new__(type(e))
    MkmquadError.__init__(out, e.message.replace(old, new), file, e.line)
    return out
