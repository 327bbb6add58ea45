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
