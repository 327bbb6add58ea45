"""Where a batch's files run: isolated local processes, or a Dask cluster.

A file can crash the process that reads it (a native library meeting a damaged file: SIGSEGV)
or hang it. So locally every file runs in a process of its own, forked from this one (no new
interpreter, no imports again: a few milliseconds). A process that dies without a result, or
runs past ``file_timeout``, is killed and the file tried once more; a second failure is
recorded as the file's error ("worker died reading this file (SIGSEGV)", "timed out after 60 s")
and the batch goes on.

On Dask each task does the same inside its worker: it runs its file in a child forked from the
worker (`core.process.run_forked`, the mechanism native parsers are isolated with), with the
``file_timeout`` deadline, and tries it once more when the child dies or runs past it; a second
failure is the file's error, with the same messages. A file therefore never kills a worker, and
the retry count is exactly one whatever the scheduler's ``distributed.scheduler.allowed-failures``
says (that count still applies to workers lost for other reasons: their ``KilledWorker`` is
recorded as the file's error too). When no worker is connected at all, a warning says so, and
what the batch waits for, every ``warn_after`` s.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from pathlib import Path

from ..core.process import die_with_parent, run_forked

#: Seconds without progress on Dask before the batch says what it is waiting for.
DASK_WARN_AFTER_S = 30.0


def failure(path: str, kind: str, message: str, seconds: float = 0.0) -> dict:
    """The result of a file that produced none: an errors-table row."""
    return {"file": path, "rows": [], "bouts": [], "seconds": seconds,
            "error": {"file": path, "error": kind, "message": message}}


def _death(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            return signal.Signals(-exitcode).name
        except ValueError:
            return f"signal {-exitcode}"
    return f"exit status {exitcode}"


def _child(task, path: str, args: tuple, conn, parent: int) -> None:
    die_with_parent(parent)  # a killed batch stops its files too
    try:
        conn.send(task(path, *args))
    finally:
        conn.close()


def run_local(todo: list[Path], task: Callable, args: tuple, workers: int,
              file_timeout: float | None, keep: Callable[[dict], None]) -> None:
    """``keep(task(str(f), *args))`` for every file, each in a forked process of its own, at
    most ``workers`` at a time; a crash or a timeout is retried once, then kept as an error."""
    import multiprocessing as mp
    from multiprocessing.connection import wait

    ctx = mp.get_context("fork")
    queue = [(str(f), 0) for f in todo]
    running: dict = {}  # receiving end -> (process, file, attempt, started)

    def failed(path: str, attempt: int, kind: str, why: str, seconds: float) -> None:
        if attempt == 0:
            queue.insert(0, (path, 1))  # once more, next
        else:
            keep(failure(path, kind, f"{why}, twice", seconds))

    while queue or running:
        while queue and len(running) < max(1, workers):
            path, attempt = queue.pop(0)
            recv, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_child, args=(task, path, args, send, os.getpid()),
                               daemon=True)
            proc.start()
            send.close()
            running[recv] = (proc, path, attempt, time.monotonic())
        for recv in wait(list(running), timeout=0.5):
            proc, path, attempt, t0 = running.pop(recv)
            try:
                result = recv.recv()
            except (EOFError, OSError):
                result = None
            recv.close()
            proc.join()
            if result is None:
                failed(path, attempt, "WorkerDied",
                       f"worker died reading this file ({_death(proc.exitcode)})",
                       time.monotonic() - t0)
            else:
                keep(result)
        if file_timeout:
            now = time.monotonic()
            for recv, (proc, path, attempt, t0) in list(running.items()):
                if now - t0 > file_timeout:
                    proc.kill()
                    proc.join()
                    recv.close()
                    del running[recv]
                    failed(path, attempt, "Timeout", f"timed out after {file_timeout:g} s",
                           now - t0)


def isolated_task(task: Callable, path: str, args: tuple, file_timeout: float | None,
                  warm: Callable | None = None) -> dict:
    """On a Dask worker: ``task(path, *args)`` in a forked child with the deadline, once more if
    the child dies or runs past it, then the file's error (the worker itself never dies).
    ``warm(*args)`` first, in the worker: the imports every child then inherits."""
    if warm is not None:
        warm(*args)
    seconds = 0.0
    for _attempt in range(2):
        t0 = time.monotonic()
        how, result = run_forked(task, (path, *args), file_timeout)
        seconds = time.monotonic() - t0
        if how == "ok":
            return result
        if how == "raised":  # a bug, not the file's damage: not tried again
            return failure(path, "internal error", result, seconds)
    if how == "died":
        return failure(path, "WorkerDied", f"worker died reading this file ({result}), twice",
                       seconds)
    return failure(path, "Timeout", f"timed out after {file_timeout:g} s, twice", seconds)


def run_dask(client, todo: list[Path], task: Callable, args: tuple,
             file_timeout: float | None, keep: Callable[[dict], None],
             warn: Callable[[str], None], warn_after: float | None = None,
             warm: Callable | None = None) -> None:
    """The same on a Dask client: every file's result kept, whatever happens to the workers
    (each file forked from its worker by `isolated_task`, after ``warm``)."""
    from dask.distributed import wait

    warn_after = warn_after or DASK_WARN_AFTER_S
    futures = {client.submit(isolated_task, task, str(f), args, file_timeout, warm, pure=False,
                             key=f"mkmquad-{i}-{Path(f).name}"): str(f)
               for i, f in enumerate(todo)}
    idle_since = time.monotonic()
    warned_at = 0.0
    while futures:
        try:
            done, _ = wait(list(futures), timeout=min(1.0, warn_after), return_when="FIRST_COMPLETED")
        except TimeoutError:
            done = set()
        now = time.monotonic()
        for fut in done:
            path = futures.pop(fut)
            keep(_result(fut, path))
            idle_since = now
        if futures and now - idle_since > warn_after and now - warned_at > warn_after:
            warned_at = now
            warn(_waiting(client, len(futures)))


def _result(fut, path: str) -> dict:
    try:
        return fut.result()
    except Exception as e:  # KilledWorker, CancelledError, a worker's own failures
        name = type(e).__name__
        why = "worker died reading this file" if name == "KilledWorker" else "the task failed"
        return failure(path, "WorkerDied" if name == "KilledWorker" else name,
                       f"{why} ({name}: {str(e).splitlines()[0][:160] if str(e) else ''})")


def _waiting(client, remaining: int) -> str:
    try:
        info = client.scheduler_info()
        workers, address = len(info.get("workers", {})), info.get("address", "?")
    except Exception as e:
        return f"the Dask scheduler does not answer ({type(e).__name__}); waiting for it to " \
               f"run the {remaining} remaining file(s)"
    if workers == 0:
        return (f"no Dask worker is connected to the scheduler at {address}: waiting for one "
                f"to run the {remaining} remaining file(s) (start one with: dask worker "
                f"{address})")
    return f"still waiting for {remaining} file(s) on {workers} Dask worker(s) at {address}"
