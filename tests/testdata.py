"""Where the test data lives.

Files we may redistribute are in ``tests/data`` and ``sample_data``. The rest of the real data
(files with no stated licence) is found through one setting, ``MKMQUAD_TEST_DATA`` (default
``../shared/data`` beside the repository); tests that need it skip with the reason when absent.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data"
SAMPLES = REPO / "sample_data"
DOG_SAMPLE = SAMPLES / "dog_D1_009_pace_trot.bvh"


def shared_data_dir() -> Path:
    return Path(os.environ.get("MKMQUAD_TEST_DATA", REPO.parent / "shared" / "data")).resolve()


def shared_file(relative: str) -> Path:
    """A file of the shared test data, or skip the test saying where it was looked for."""
    path = shared_data_dir() / relative
    if not path.exists():
        pytest.skip(f"test data {relative} not found under {shared_data_dir()} "
                    "(set MKMQUAD_TEST_DATA)")
    return path


#: Every fuzz case must end within this time (a hang is a failure, not a slow pass).
FUZZ_SECONDS = 5.0


def bounded(fn, seconds: float = FUZZ_SECONDS, megabytes: float | None = None):
    """``fn()``, asserting it took under ``seconds`` and, when ``megabytes`` is given, that its
    peak Python allocation (tracemalloc) stayed under it — exceptions pass through."""
    import time
    import tracemalloc

    if megabytes is not None:
        tracemalloc.start()
    t0 = time.perf_counter()
    try:
        return fn()
    finally:
        elapsed = time.perf_counter() - t0
        peak = 0
        if megabytes is not None:
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
        assert elapsed < seconds, f"took {elapsed:.2f} s (bound {seconds} s)"
        assert megabytes is None or peak < megabytes * 2**20, \
            f"peak {peak / 2**20:.0f} MB (bound {megabytes} MB)"
