"""A native crash reported in one line.

A damaged file can crash a native library (HDF5, a video codec, a compiled kernel) with SIGSEGV:
the process dies at once, Python's own handlers never run, and the user sees "Segmentation fault"
or nothing. ``faulthandler`` would print a C-level dump of every thread — many lines, no file
name. So the command runs in a child forked after the imports (copy-on-write: milliseconds, no
second interpreter start), and this process, which only waits, turns the child's death by a
signal into one line naming the input: ``mkmquad: error: FILE: the process crashed (SIGSEGV)
...``, exit status 3 like any internal error. Ctrl-C and SIGTERM reach the child, whose atomic
writers remove their temp files (SIGTERM becomes an exit); ``MKMQUAD_NO_FORK=1`` runs the command
in this process (for a debugger).
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Callable

from ..core.process import die_with_parent

#: Signals that mean "the process crashed", not "it was asked to stop".
CRASHES = {signal.SIGSEGV, signal.SIGBUS, signal.SIGILL, signal.SIGFPE, signal.SIGABRT}

#: True in the process that runs one command and ends (the forked child, or this process with
#: MKMQUAD_NO_FORK): what it holds never needs collecting (`common.freeze_imports`). False
#: where a command is called in a longer-lived process (tests, a notebook).
one_shot = False


def _exit_on_term(signum, frame):
    raise SystemExit(128 + signum)  # unwinds: the atomic writers remove their temp files


def run_guarded(command: Callable[[], None], argv: list[str] | None = None) -> None:
    global one_shot
    argv = sys.argv if argv is None else argv
    signal.signal(signal.SIGTERM, _exit_on_term)
    one_shot = True
    if os.environ.get("MKMQUAD_NO_FORK") or not hasattr(os, "fork"):
        command()
        return
    sys.stdout.flush()
    sys.stderr.flush()
    parent = os.getpid()
    # The collector in the child then never touches what the parent imported (copy-on-write
    # pages stay shared): the gc module's own advice for fork without exec.
    import gc

    gc.freeze()
    pid = os.fork()
    if pid == 0:  # the child: the command itself
        die_with_parent(parent)
        code = 0
        try:
            command()
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
            if isinstance(e.code, str):
                sys.stderr.write(e.code + "\n")
        except KeyboardInterrupt:
            code = 130
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(code)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the child (same group)
    signal.signal(signal.SIGTERM, lambda s, f: os.kill(pid, signal.SIGTERM))
    while True:
        try:
            _, status = os.waitpid(pid, 0)
            break
        except ChildProcessError:
            _leave(3)
        except InterruptedError:
            continue
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        if sig in (signal.SIGINT, signal.SIGTERM):
            _leave(128 + sig)
        sys.stderr.write(crash_message(sig, argv) + "\n")
        _leave(3)
    _leave(os.WEXITSTATUS(status))


def _leave(code: int) -> None:
    """The waiting parent ends at once, its interpreter not torn down: it holds nothing to
    close but its standard streams, and freeing every imported module's objects is CPU no one
    sees (~20-40 ms after analyze's imports; the child ends the same way)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more to say there
            pass
    os._exit(code)


def crash_message(sig: int, argv: list[str]) -> str:
    try:
        name = signal.Signals(sig).name
    except ValueError:
        name = f"signal {sig}"
    files = [a for a in argv[1:] if not a.startswith("-") and os.path.isfile(a)]
    where = f"{files[0]}: " if files else ""
    if sig in CRASHES:
        why = (f"the process crashed ({name}) — a damaged file meeting a native library, or a bug; "
               "no output is half-written (rerun with MKMQUAD_NO_FORK=1 MKMQUAD_DEBUG=1 and "
               "report it)")
    elif sig == signal.SIGKILL:
        why = "the process was killed (SIGKILL: out of memory?)"
    else:
        why = f"the process died ({name})"
    return f"mkmquad: error: {where}{why}"
