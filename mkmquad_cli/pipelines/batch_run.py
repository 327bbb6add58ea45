"""Where a batch's files run: isolated local processes, or a Dask cluster.

A file can crash the process that reads it (a native library meeting a damaged file: SIGSEGV)
or hang it. So locally every file runs in a process of its own, forked from this one (no new
interpreter, no imports again: a few milliseconds). A process that dies without a result, or
runs past ``file_timeout``, is killed and the file tried once more; a second failure is
recorded as the file's error ("worker died reading this file (SIGSEGV)", "timed out after 60 s")
and the batch goes on.

On Dask the scheduler restarts a dead worker and reschedules its task (as many times as its own
``distributed.scheduler.allowed-failures`` says); when it gives up (``KilledWorker``) the file
is recorded the same way. A file processing past ``file_timeout`` has its worker restarted (a
running Python thread cannot be stopped otherwise) and is recorded as timed out. When no worker
is connected at all, a warning says so, and what the batch waits for, every ``warn_after`` s.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from pathlib import Path

from ..core.process import die_with_parent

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


def run_dask(client, todo: list[Path], task: Callable, args: tuple,
             file_timeout: float | None, keep: Callable[[dict], None],
             warn: Callable[[str], None], warn_after: float | None = None) -> None:
    """The same on a Dask client: every file's result kept, whatever happens to the workers."""
    from dask.distributed import wait

    warn_after = warn_after or DASK_WARN_AFTER_S
    futures = {client.submit(task, str(f), *args, pure=False,
                             key=f"mkmquad-{i}-{Path(f).name}"): str(f)
               for i, f in enumerate(todo)}
    started: dict[str, float] = {}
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
        if file_timeout:
            _restart_hung(client, futures, started, file_timeout, keep, now)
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


def _restart_hung(client, futures: dict, started: dict, timeout: float, keep, now: float):
    """Files processing for longer than ``timeout``: their worker restarted, the file kept as
    timed out (the scheduler would otherwise run it again elsewhere)."""
    try:
        processing = client.processing()
    except Exception:  # the scheduler is gone: nothing to learn this round
        return
    by_key = {f.key: f for f in futures}
    for worker, keys in processing.items():
        for key in keys:
            started.setdefault(key, now)
            fut = by_key.get(key)
            if fut is not None and now - started[key] > timeout:
                path = futures.pop(fut)
                fut.cancel()
                keep(failure(path, "Timeout", f"timed out after {timeout:g} s (its Dask "
                                             f"worker {worker} restarted)", now - started[key]))
                try:
                    client.restart_workers([worker])
                except Exception:  # no nanny: the worker cannot be restarted; say so later
                    pass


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
